//! The contract and the router agree: every routed path is in `openapi.yaml` and every documented path
//! is routed, and on a live server each path answers exactly the documented methods (others get 405).

use std::collections::{BTreeMap, BTreeSet};

use crate::support::spawn_app;

/// Paths and their methods from `openapi.yaml` (its `paths:` section, two-space-indented keys).
fn documented() -> BTreeMap<String, BTreeSet<String>> {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/openapi.yaml")).unwrap();
    let mut paths = BTreeMap::new();
    let mut current: Option<String> = None;
    let mut in_paths = false;
    for line in text.lines() {
        if !line.starts_with(' ') {
            in_paths = line.starts_with("paths:");
            current = None;
            continue;
        }
        if !in_paths {
            continue;
        }
        if let Some(path) = line.strip_prefix("  /").and_then(|l| l.strip_suffix(':')) {
            let path = format!("/{path}");
            paths.insert(path.clone(), BTreeSet::new());
            current = Some(path);
        } else if let (Some(path), Some(method)) = (
            &current,
            line.strip_prefix("    ").and_then(|l| l.strip_suffix(':')),
        ) && ["get", "post", "put", "delete", "patch"].contains(&method)
        {
            paths.get_mut(path).unwrap().insert(method.to_uppercase());
        }
    }
    paths
}

#[test]
fn every_route_is_documented_and_every_documented_path_is_routed() {
    let routed: BTreeSet<String> = clausal::api::routes()
        .into_iter()
        .map(|(p, _)| p.to_string())
        .collect();
    let spec: BTreeSet<String> = documented().into_keys().collect();
    assert_eq!(routed, spec, "router paths vs openapi.yaml paths");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn each_path_answers_exactly_its_documented_methods() {
    let app = spawn_app().await;
    for (path, methods) in documented() {
        let url = format!("{}{}", app.base, path.replace("{id}", "unknown-id"));
        for method in ["GET", "POST", "PUT", "DELETE", "PATCH"] {
            let status = app
                .http
                .request(method.parse().unwrap(), &url)
                .header("content-type", "application/json")
                .body("{}")
                .send()
                .await
                .unwrap()
                .status()
                .as_u16();
            if methods.contains(method) {
                assert_ne!(status, 405, "{method} {path} is documented but not routed");
                assert!(status < 500, "{method} {path} failed with {status}");
            } else {
                assert_eq!(status, 405, "{method} {path} is routed but not documented");
            }
        }
    }
    app.stop().await;
}

#[test]
fn clausal_openapi_prints_the_contract() {
    let out = crate::support::clausal(&["openapi"], None);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(
        text,
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/openapi.yaml")).unwrap()
    );
}

/// The values of the one-line `enum: [...]` under `    NAME:` in the spec's schemas.
fn schema_enum(name: &str) -> BTreeSet<String> {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/openapi.yaml")).unwrap();
    let start = text
        .find(&format!("\n    {name}:\n"))
        .unwrap_or_else(|| panic!("schema {name}"));
    let line = text[start..]
        .lines()
        .find_map(|l| l.trim().strip_prefix("enum: ["))
        .unwrap();
    line.trim_end_matches(']')
        .split(',')
        .map(|v| v.trim().to_string())
        .collect()
}

#[test]
fn the_spec_names_exactly_the_presets_and_approximators_there_are() {
    let presets: BTreeSet<String> = clausal::rl::presets::all()
        .into_iter()
        .map(|p| p.name)
        .collect();
    assert_eq!(schema_enum("PresetName"), presets);
    let envs: BTreeSet<String> = clausal::env::specs()
        .iter()
        .map(|s| s.name.to_string())
        .collect();
    assert_eq!(schema_enum("EnvName"), envs);
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/openapi.yaml")).unwrap();
    // The Agent schema's approximator, and the kinds the configuration's Approximator discriminates.
    let agent_kinds: BTreeSet<&str> = text
        .lines()
        .find_map(|l| {
            l.trim()
                .strip_prefix("approximator: {type: string, enum: [")?
                .split(']')
                .next()
        })
        .expect("the Agent schema's approximator")
        .split(", ")
        .collect();
    let start = text
        .find("\n    Approximator:\n")
        .expect("an Approximator schema");
    let mapping = &text[start..][text[start..].find("mapping:").expect("a discriminator")..];
    let config_kinds: BTreeSet<&str> = mapping
        .lines()
        .skip(1)
        .map_while(|l| {
            l.strip_prefix("          ")?
                .split_once(": \"#/components/schemas/")
        })
        .map(|(kind, _)| kind)
        .collect();
    assert_eq!(agent_kinds, config_kinds);
    for preset in clausal::rl::presets::all() {
        let kind = preset.config.approximator.kind();
        assert!(config_kinds.contains(kind), "the spec lacks {kind}");
    }
}

/// A code's name as clients read it (its JSON string).
fn name(code: &impl serde::Serialize) -> String {
    serde_json::to_value(code)
        .ok()
        .and_then(|v| v.as_str().map(String::from))
        .expect("codes serialize as strings")
}

/// The section of docs/api.md under `heading` (to the next `## ` heading) and the codes its table
/// rows name.
fn catalogue(heading: &str) -> (String, BTreeSet<String>) {
    let docs =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/api.md")).unwrap();
    let start = docs
        .find(heading)
        .unwrap_or_else(|| panic!("a {heading} section"));
    let body = &docs[start + heading.len()..];
    let section = &body[..body.find("\n## ").unwrap_or(body.len())];
    let codes = section
        .lines()
        .filter_map(|l| l.strip_prefix("| `")?.split('`').next())
        .map(str::to_string)
        .collect();
    (section.to_string(), codes)
}

#[test]
fn the_error_codes_are_one_list_in_the_server_the_spec_and_the_docs() {
    use clausal::api::errors::ErrorCode;
    let codes: BTreeSet<String> = ErrorCode::ALL.iter().map(name).collect();
    assert_eq!(schema_enum("ErrorCode"), codes);
    let (catalogue, listed) = catalogue("## Error codes");
    assert_eq!(listed, codes, "docs/api.md's catalogue");
    for code in ErrorCode::ALL {
        let row = format!("| `{}` | {} |", name(&code), code.status().as_u16());
        assert!(catalogue.contains(&row), "the catalogue gives {row}");
    }
}

#[test]
fn the_reason_codes_are_one_list_in_the_server_the_spec_and_the_docs() {
    use clausal::hub::reason::ReasonCode;
    let codes: BTreeSet<String> = ReasonCode::ALL.iter().map(name).collect();
    assert_eq!(schema_enum("ReasonCode"), codes);
    let (_, listed) = catalogue("## Reason codes");
    assert_eq!(listed, codes, "docs/api.md's reason catalogue");
}

/// Each operation's `x-required-action` in `openapi.yaml`, by method and path; `None` for
/// operations that need no action (open, or any token).
fn documented_roles() -> BTreeMap<(String, String), Option<String>> {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/openapi.yaml")).unwrap();
    let mut roles = BTreeMap::new();
    let (mut path, mut method, mut in_paths) = (None::<String>, None::<String>, false);
    for line in text.lines() {
        if !line.starts_with(' ') {
            in_paths = line.starts_with("paths:");
            continue;
        }
        if !in_paths {
            continue;
        }
        if let Some(p) = line.strip_prefix("  /").and_then(|l| l.strip_suffix(':')) {
            path = Some(format!("/{p}"));
        } else if let Some(m) = line.strip_prefix("    ").and_then(|l| l.strip_suffix(':'))
            && ["get", "post", "put", "delete", "patch"].contains(&m)
        {
            method = Some(m.to_uppercase());
            roles.insert((m.to_uppercase(), path.clone().unwrap()), None);
        } else if let Some(role) = line.strip_prefix("      x-required-action: ") {
            roles.insert(
                (method.clone().unwrap(), path.clone().unwrap()),
                Some(role.to_string()),
            );
        }
    }
    roles
}

#[test]
fn every_operation_names_the_action_the_scope_table_needs() {
    use clausal::api::scopes::{Need, SCOPES};
    let documented = documented_roles();
    for scope in SCOPES {
        let wanted = match scope.need {
            Need::Action(action) => Some(action.as_str().to_string()),
            Need::Open | Need::AnyKey => None,
        };
        let key = (scope.method.to_string(), scope.route.to_string());
        assert_eq!(
            documented.get(&key),
            Some(&wanted),
            "{} {} in openapi.yaml",
            key.0,
            key.1
        );
    }
    assert_eq!(documented.len(), SCOPES.len());
}
