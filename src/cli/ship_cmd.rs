//! `clausal export-policy` and `clausal verify`: a running server's agent policy written out as C,
//! Rust or Python source, and a property of it checked over a box of observations
//! (`GET …/policy/export`, `POST …/verify`).

use std::time::Duration;

use clap::{Args, ValueEnum};
use serde_json::{Map, Value, json};

use super::CliError;
use super::http;

/// Where the server is and how to reach it.
#[derive(Debug, Args)]
pub struct ServerArgs {
    /// The server's address.
    #[arg(long, env = "CLAUSAL_ADDR", default_value = "127.0.0.1:8080")]
    addr: String,
    /// Bearer token of a protected server.
    #[arg(long, env = "CLAUSAL_TOKEN", hide_env_values = true)]
    token: Option<String>,
}

/// Which of an agent's policies.
#[derive(Debug, Clone, Copy, ValueEnum)]
enum Policy {
    Served,
    Full,
    Compact,
}

impl Policy {
    fn name(self) -> &'static str {
        match self {
            Policy::Served => "served",
            Policy::Full => "full",
            Policy::Compact => "compact",
        }
    }
}

/// The language of an export.
#[derive(Debug, Clone, Copy, ValueEnum)]
enum Format {
    C,
    Rust,
    Python,
}

#[derive(Debug, Args)]
pub struct ExportArgs {
    /// The agent's id.
    agent: String,
    /// The language.
    #[arg(long, value_enum, default_value = "c")]
    format: Format,
    /// The policy: the one it serves, its machine, or its compact policy.
    #[arg(long, value_enum, default_value = "served")]
    policy: Policy,
    /// Write the source here instead of to stdout.
    #[arg(long)]
    out: Option<std::path::PathBuf>,
    #[command(flatten)]
    server: ServerArgs,
}

#[derive(Debug, Args)]
pub struct VerifyArgs {
    /// The agent's id.
    agent: String,
    /// A feature's interval, `name=low:high` (either end may be left empty for an open end);
    /// repeat for more features. Features not named are unbounded.
    #[arg(long = "region", value_name = "NAME=LOW:HIGH")]
    region: Vec<String>,
    /// The property: none of these actions is ever taken (names or indices, comma separated).
    #[arg(long, value_delimiter = ',', conflicts_with_all = ["always", "q_margin_at_least"])]
    never: Vec<String>,
    /// The property: this action is always taken.
    #[arg(long, conflicts_with = "q_margin_at_least")]
    always: Option<String>,
    /// The property (machines): the greedy action's Q-value leads every other by at least this.
    #[arg(long)]
    q_margin_at_least: Option<f64>,
    /// The policy: the one it serves, its machine, or its compact policy.
    #[arg(long, value_enum, default_value = "served")]
    policy: Policy,
    /// The most cells to check.
    #[arg(long)]
    max_cells: Option<u64>,
    #[command(flatten)]
    server: ServerArgs,
}

/// Long enough for the largest verification the server allows (it answers 408 itself at 60 s).
const TIMEOUT: Duration = Duration::from_secs(90);

fn send(
    server: &ServerArgs,
    method: &str,
    path: &str,
    body: Option<&Value>,
) -> Result<String, CliError> {
    let authority = http::authority(&server.addr)?;
    let body = body.map(|b| b.to_string().into_bytes());
    let response = http::request(
        &authority,
        method,
        path,
        server.token.as_deref(),
        body.as_deref(),
        TIMEOUT,
    )?;
    if response.status != 200 {
        let message = serde_json::from_str::<Value>(&response.body)
            .ok()
            .and_then(|v| v["error"]["message"].as_str().map(str::to_string))
            .unwrap_or(response.body);
        return Err(format!("{} (status {})", message, response.status).into());
    }
    Ok(response.body)
}

pub fn export(args: ExportArgs) -> Result<(), CliError> {
    let format = match args.format {
        Format::C => "c",
        Format::Rust => "rust",
        Format::Python => "python",
    };
    let path = format!(
        "/v1/agents/{}/policy/export?format={format}&policy={}",
        args.agent,
        args.policy.name()
    );
    let source = send(&args.server, "GET", &path, None)?;
    match &args.out {
        Some(file) => std::fs::write(file, source)?,
        None => print!("{source}"),
    }
    Ok(())
}

/// `name=low:high` as (name, [low, high]) with null for an empty end.
fn interval(text: &str) -> Result<(String, Value), CliError> {
    let (name, range) = text
        .split_once('=')
        .ok_or_else(|| format!("--region {text:?}: expected NAME=LOW:HIGH"))?;
    let (low, high) = range
        .split_once(':')
        .ok_or_else(|| format!("--region {text:?}: expected NAME=LOW:HIGH"))?;
    let end = |s: &str| -> Result<Value, CliError> {
        if s.trim().is_empty() {
            return Ok(Value::Null);
        }
        let x: f64 = s
            .trim()
            .parse()
            .map_err(|_| format!("--region {text:?}: {s:?} is not a number"))?;
        Ok(json!(x))
    };
    Ok((name.to_string(), json!([end(low)?, end(high)?])))
}

/// The request body of `clausal verify`.
fn verify_body(args: &VerifyArgs) -> Result<Value, CliError> {
    let mut region = Map::new();
    for text in &args.region {
        let (name, bounds) = interval(text)?;
        region.insert(name, bounds);
    }
    let property = match (&args.never[..], &args.always, args.q_margin_at_least) {
        ([], Some(action), None) => json!({"always": action}),
        ([], None, Some(x)) => json!({"q_margin_at_least": x}),
        (never, None, None) if !never.is_empty() => json!({"never": never}),
        _ => return Err("give one property: --never, --always or --q-margin-at-least".into()),
    };
    let mut body = json!({"region": region, "property": property, "policy": args.policy.name()});
    if let Some(n) = args.max_cells {
        body["max_cells"] = json!(n);
    }
    Ok(body)
}

/// Prints the verdict; an error when the property does not hold, so scripts can branch on the
/// exit code.
pub fn verify(args: VerifyArgs) -> Result<(), CliError> {
    let body = verify_body(&args)?;
    let answer = send(
        &args.server,
        "POST",
        &format!("/v1/agents/{}/verify", args.agent),
        Some(&body),
    )?;
    println!("{answer}");
    let answer: Value = serde_json::from_str(&answer)?;
    if answer["holds"] == true {
        Ok(())
    } else {
        Err(format!(
            "the property does not hold: at {} the policy takes {}",
            answer["counterexample"], answer["action_name"]
        )
        .into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_region_reads_open_ends_as_null_and_refuses_what_is_not_a_number() {
        assert_eq!(
            interval("pole_angle=0.1:0.2").unwrap(),
            ("pole_angle".into(), json!([0.1, 0.2]))
        );
        assert_eq!(interval("x=:3").unwrap().1, json!([null, 3.0]));
        assert_eq!(interval("x=-1:").unwrap().1, json!([-1.0, null]));
        assert!(interval("x=a:1").is_err());
        assert!(interval("x").is_err());
        assert!(interval("x=1").is_err());
    }
}
