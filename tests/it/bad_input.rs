//! Bad input gets a clear error and changes nothing: a table of requests, each with the status and
//! error code it must get, checked against an unchanged agent list.

use serde_json::{Value, json};

use crate::support::{TestApp, small_agent, spawn_app_with};

/// What a request sends.
enum Body {
    None,
    Json(Value),
    Raw(&'static str, Option<&'static str>),
    Big(usize),
}

struct Case {
    name: &'static str,
    method: &'static str,
    path: String,
    body: Body,
    token: Option<&'static str>,
    status: u16,
    code: &'static str,
}

fn case(
    name: &'static str,
    method: &'static str,
    path: impl Into<String>,
    body: Body,
    status: u16,
    code: &'static str,
) -> Case {
    Case {
        name,
        method,
        path: path.into(),
        body,
        token: Some(TOKEN),
        status,
        code,
    }
}

const TOKEN: &str = "s3cret-token";

async fn send(app: &TestApp, c: &Case) -> (u16, Value) {
    let url = format!("{}{}", app.base, c.path);
    let mut request = match c.method {
        "GET" => app.http.get(&url),
        "POST" => app.http.post(&url),
        "PUT" => app.http.put(&url),
        "DELETE" => app.http.delete(&url),
        other => panic!("unknown method {other}"),
    };
    if let Some(token) = c.token {
        request = request.bearer_auth(token);
    }
    request = match &c.body {
        Body::None => request,
        Body::Json(v) => request.json(v),
        Body::Raw(text, content_type) => {
            let r = request.body(*text);
            match content_type {
                Some(ct) => r.header("content-type", *ct),
                None => r,
            }
        }
        Body::Big(n) => request
            .header("content-type", "application/json")
            .body(format!("{{\"name\":\"{}\"}}", "x".repeat(*n))),
    };
    let response = request.send().await.expect("request");
    let status = response.status().as_u16();
    let text = response.text().await.unwrap_or_default();
    (
        status,
        serde_json::from_str(&text).unwrap_or(Value::String(text)),
    )
}

/// Creates an agent with the token and returns its id.
async fn authed(app: &TestApp, body: Value) -> String {
    let r = app
        .http
        .post(format!("{}/v1/agents", app.base))
        .bearer_auth(TOKEN)
        .json(&body)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 201);
    r.json::<Value>().await.unwrap()["id"]
        .as_str()
        .unwrap()
        .to_string()
}

async fn snapshot(app: &TestApp) -> Vec<(String, String, u64)> {
    app.hub
        .list()
        .iter()
        .map(|a| {
            let s = a.state();
            (a.id().to_string(), s.status.name().to_string(), s.episodes)
        })
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_requests_get_the_right_status_and_code_and_change_nothing() {
    let app = spawn_app_with(
        clausal::hub::HubOptions {
            workers: 1,
            max_agents: 3,
            ..Default::default()
        },
        clausal::api::ApiOptions {
            token: Some(TOKEN.into()),
            max_body_bytes: 64 << 10,
            ..Default::default()
        },
    )
    .await;
    let tm = authed(&app, small_agent("tm")).await;
    let mlp = authed(&app, json!({"preset": "cartpole-dqn"})).await;
    let base_cfg = json!({"preset": "cartpole-tm"});
    let with = |patch: Value| {
        let mut v = base_cfg.clone();
        v["config"] = patch;
        Body::Json(v)
    };
    let cases = vec![
        case(
            "malformed JSON",
            "POST",
            "/v1/agents",
            Body::Raw("{\"preset\": ", Some("application/json")),
            400,
            "malformed_json",
        ),
        case(
            "not JSON content type",
            "POST",
            "/v1/agents",
            Body::Raw("{}", Some("text/plain")),
            415,
            "unsupported_media_type",
        ),
        case(
            "a null config",
            "POST",
            "/v1/agents",
            Body::Json(json!({"preset": "cartpole-tm", "config": null})),
            422,
            "invalid_value",
        ),
        case(
            "wrong type for name",
            "POST",
            "/v1/agents",
            Body::Json(json!({"name": 5, "preset": "cartpole-tm"})),
            422,
            "invalid_value",
        ),
        case(
            "unknown top-level field",
            "POST",
            "/v1/agents",
            Body::Json(json!({"preset": "cartpole-tm", "colour": "red"})),
            422,
            "invalid_value",
        ),
        case(
            "unknown preset",
            "POST",
            "/v1/agents",
            Body::Json(json!({"preset": "pong-tm"})),
            422,
            "unknown_preset",
        ),
        case(
            "neither preset nor config",
            "POST",
            "/v1/agents",
            Body::Json(json!({"name": "x"})),
            422,
            "invalid_config",
        ),
        case(
            "name too long",
            "POST",
            "/v1/agents",
            Body::Json(json!({"name": "n".repeat(65), "preset": "cartpole-tm"})),
            422,
            "invalid_value",
        ),
        case(
            "empty name",
            "POST",
            "/v1/agents",
            Body::Json(json!({"name": "", "preset": "cartpole-tm"})),
            422,
            "invalid_value",
        ),
        case(
            "config not an object",
            "POST",
            "/v1/agents",
            with(json!(5)),
            422,
            "invalid_config",
        ),
        case(
            "unknown environment",
            "POST",
            "/v1/agents",
            with(json!({"env": "Pong-v5"})),
            422,
            "invalid_config",
        ),
        case(
            "zero clauses",
            "POST",
            "/v1/agents",
            with(json!({"approximator": {"tm": {"clauses": 0}}})),
            422,
            "invalid_config",
        ),
        case(
            "too many clauses",
            "POST",
            "/v1/agents",
            with(json!({"approximator": {"tm": {"clauses": 100_001}}})),
            422,
            "invalid_config",
        ),
        case(
            "specificity below 1",
            "POST",
            "/v1/agents",
            with(json!({"approximator": {"tm": {"s": 0.5}}})),
            422,
            "invalid_config",
        ),
        case(
            "gamma above 1",
            "POST",
            "/v1/agents",
            with(json!({"gamma": 1.5})),
            422,
            "invalid_config",
        ),
        case(
            "unknown config field",
            "POST",
            "/v1/agents",
            with(json!({"training": {"speed": "max"}})),
            422,
            "invalid_config",
        ),
        case(
            "states not a power of two",
            "POST",
            "/v1/agents",
            with(json!({"approximator": {"tm": {"states": 100}}})),
            422,
            "invalid_config",
        ),
        case(
            "oversized body",
            "POST",
            "/v1/agents",
            Body::Big(100 << 10),
            413,
            "body_too_large",
        ),
        case(
            "unknown agent",
            "GET",
            "/v1/agents/nope",
            Body::None,
            404,
            "not_found",
        ),
        case(
            "train unknown agent",
            "POST",
            "/v1/agents/nope/train",
            Body::Json(json!({"episodes": 1})),
            404,
            "not_found",
        ),
        case(
            "zero episodes",
            "POST",
            format!("/v1/agents/{tm}/train"),
            Body::Json(json!({"episodes": 0})),
            422,
            "invalid_value",
        ),
        case(
            "episodes and steps",
            "POST",
            format!("/v1/agents/{tm}/train"),
            Body::Json(json!({"episodes": 5, "steps": 5})),
            422,
            "invalid_value",
        ),
        case(
            "no budget",
            "POST",
            format!("/v1/agents/{tm}/train"),
            Body::Json(json!({})),
            422,
            "invalid_value",
        ),
        case(
            "negative episodes",
            "POST",
            format!("/v1/agents/{tm}/train"),
            Body::Json(json!({"episodes": -3})),
            422,
            "invalid_value",
        ),
        case(
            "pause a created agent",
            "POST",
            format!("/v1/agents/{tm}/pause"),
            Body::Json(json!({})),
            409,
            "invalid_state",
        ),
        case(
            "resume a created agent",
            "POST",
            format!("/v1/agents/{tm}/resume"),
            Body::Json(json!({})),
            409,
            "invalid_state",
        ),
        case(
            "stop a created agent",
            "POST",
            format!("/v1/agents/{tm}/stop"),
            Body::Json(json!({})),
            409,
            "invalid_state",
        ),
        case(
            "observation too short",
            "POST",
            format!("/v1/agents/{tm}/act"),
            Body::Json(json!({"observation": [0.0, 1.0]})),
            409,
            "env_mismatch",
        ),
        case(
            "observation overflows float32",
            "POST",
            format!("/v1/agents/{tm}/act"),
            Body::Json(json!({"observation": [0.0, 1e39, 0.0, 0.0]})),
            422,
            "invalid_value",
        ),
        case(
            "observation of strings",
            "POST",
            format!("/v1/agents/{tm}/act"),
            Body::Json(json!({"observation": ["a", "b", "c", "d"]})),
            422,
            "invalid_value",
        ),
        case(
            "NaN is not JSON",
            "POST",
            format!("/v1/agents/{tm}/act"),
            Body::Raw(
                "{\"observation\": [NaN, 0, 0, 0]}",
                Some("application/json"),
            ),
            400,
            "malformed_json",
        ),
        case(
            "zero evaluation episodes",
            "POST",
            format!("/v1/agents/{tm}/evaluate"),
            Body::Json(json!({"episodes": 0})),
            422,
            "invalid_value",
        ),
        case(
            "too many evaluation episodes",
            "POST",
            format!("/v1/agents/{tm}/evaluate"),
            Body::Json(json!({"episodes": 5000})),
            422,
            "invalid_value",
        ),
        case(
            "unknown action name",
            "GET",
            format!("/v1/agents/{tm}/clauses?action=jump"),
            Body::None,
            409,
            "env_mismatch",
        ),
        case(
            "an action of another environment",
            "GET",
            format!("/v1/agents/{tm}/clauses?action=2"),
            Body::None,
            409,
            "env_mismatch",
        ),
        case(
            "a null evaluation seed",
            "POST",
            format!("/v1/agents/{tm}/evaluate"),
            Body::Json(json!({"episodes": 1, "seed": null})),
            422,
            "invalid_value",
        ),
        case(
            "clause limit zero",
            "GET",
            format!("/v1/agents/{tm}/clauses?limit=0"),
            Body::None,
            422,
            "invalid_value",
        ),
        case(
            "unknown sort",
            "GET",
            format!("/v1/agents/{tm}/clauses?sort=random"),
            Body::None,
            422,
            "invalid_value",
        ),
        case(
            "clauses of an MLP",
            "GET",
            format!("/v1/agents/{mlp}/clauses"),
            Body::None,
            409,
            "not_interpretable",
        ),
        case(
            "page limit zero",
            "GET",
            format!("/v1/agents/{tm}/episodes?limit=0"),
            Body::None,
            422,
            "invalid_value",
        ),
        case(
            "bad cursor",
            "GET",
            "/v1/agents?cursor=abc",
            Body::None,
            422,
            "invalid_value",
        ),
        case(
            "unknown query parameter",
            "GET",
            "/v1/agents?colour=red",
            Body::None,
            422,
            "invalid_value",
        ),
        case(
            "negative rollout seed",
            "GET",
            format!("/v1/agents/{tm}/rollout?seed=-1"),
            Body::None,
            422,
            "invalid_value",
        ),
        case(
            "unknown route",
            "GET",
            "/v1/teapot",
            Body::None,
            404,
            "not_found",
        ),
        case(
            "wrong method",
            "PUT",
            "/v1/agents",
            Body::Json(json!({})),
            405,
            "method_not_allowed",
        ),
        Case {
            token: None,
            ..case(
                "missing token",
                "GET",
                "/v1/agents",
                Body::None,
                401,
                "unauthorized",
            )
        },
        Case {
            token: Some("wrong"),
            ..case(
                "wrong token",
                "POST",
                "/v1/agents",
                Body::Json(json!({"preset": "cartpole-tm"})),
                401,
                "unauthorized",
            )
        },
    ];
    let before = snapshot(&app).await;
    for c in &cases {
        let (status, body) = send(&app, c).await;
        assert_eq!(status, c.status, "{}: {body}", c.name);
        assert_eq!(body["error"]["code"], c.code, "{}: {body}", c.name);
        assert!(
            !body["error"]["message"].as_str().unwrap_or("").is_empty(),
            "{}: a message",
            c.name
        );
        assert_eq!(
            snapshot(&app).await,
            before,
            "{} changed the agents",
            c.name
        );
    }

    // Health needs no token; a third agent fits, a fourth is over the limit.
    let health = app
        .http
        .get(format!("{}/v1/health", app.base))
        .send()
        .await
        .unwrap();
    assert_eq!(health.status().as_u16(), 200);
    authed(&app, small_agent("third")).await;
    let full = snapshot(&app).await;
    let over = case(
        "over the agent limit",
        "POST",
        "/v1/agents",
        Body::Json(small_agent("fourth")),
        429,
        "too_many_agents",
    );
    let (status, body) = send(&app, &over).await;
    assert_eq!(
        (status, body["error"]["code"].as_str()),
        (429, Some("too_many_agents")),
        "{body}"
    );
    let retry = app
        .http
        .post(format!("{}/v1/agents", app.base))
        .bearer_auth(TOKEN)
        .json(&small_agent("fifth"))
        .send()
        .await
        .unwrap();
    assert_eq!(retry.status().as_u16(), 429);
    assert_eq!(
        retry
            .headers()
            .get("retry-after")
            .and_then(|v| v.to_str().ok()),
        Some(clausal::api::RETRY_AFTER_SECONDS),
        "a 429 says when to try again"
    );
    assert_eq!(snapshot(&app).await, full);

    // A second training request while the first runs is a conflict.
    let train = |episodes: u64| {
        case(
            "train",
            "POST",
            format!("/v1/agents/{tm}/train"),
            Body::Json(json!({"episodes": episodes})),
            0,
            "",
        )
    };
    assert_eq!(send(&app, &train(10_000_000)).await.0, 202);
    let (status, body) = send(&app, &train(5)).await;
    assert_eq!(
        (status, body["error"]["code"].as_str()),
        (409, Some("invalid_state")),
        "{body}"
    );
    assert_eq!(
        send(
            &app,
            &case(
                "stop",
                "POST",
                format!("/v1/agents/{tm}/stop"),
                Body::Json(json!({})),
                0,
                ""
            )
        )
        .await
        .0,
        202
    );
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_query_token_is_decoded_and_accepted_only_on_websocket_streams() {
    // Characters that percent-encoding changes, as in base64 tokens.
    const ODD: &str = "a+b/c=d%e";
    let app = spawn_app_with(
        clausal::hub::HubOptions::default(),
        clausal::api::ApiOptions {
            token: Some(ODD.into()),
            ..Default::default()
        },
    )
    .await;
    let encoded: String = url_encode(ODD);
    let ws = |query: String| {
        let url = format!("{}/v1/stream{query}", app.ws_base);
        async move { tokio_tungstenite::connect_async(url).await.map(|_| ()) }
    };
    assert!(
        ws(format!("?token={encoded}")).await.is_ok(),
        "decoded token"
    );
    for (query, why) in [
        (format!("?token={ODD}"), "an unencoded + is a space"),
        (String::new(), "no token"),
    ] {
        match ws(query).await {
            Err(tokio_tungstenite::tungstenite::Error::Http(response)) => {
                assert_eq!(response.status(), 401, "{why}");
            }
            other => panic!("{why}: expected a 401 refusal, got {other:?}"),
        }
    }
    // Header auth works on the stream too (what `clausal watch` sends).
    let mut request =
        tokio_tungstenite::tungstenite::client::IntoClientRequest::into_client_request(format!(
            "{}/v1/stream",
            app.ws_base
        ))
        .unwrap();
    request
        .headers_mut()
        .insert("authorization", format!("Bearer {ODD}").parse().unwrap());
    assert!(tokio_tungstenite::connect_async(request).await.is_ok());
    // Ordinary routes do not take the token from the query.
    let response = app
        .http
        .get(format!("{}/v1/agents?token={encoded}", app.base))
        .send()
        .await
        .unwrap();
    assert_eq!(response.status().as_u16(), 401);
    let response = app
        .http
        .get(format!("{}/v1/agents", app.base))
        .bearer_auth(ODD)
        .send()
        .await
        .unwrap();
    assert_eq!(response.status().as_u16(), 200);
    app.stop().await;
}

/// Percent-encodes everything but unreserved characters.
fn url_encode(text: &str) -> String {
    text.bytes()
        .map(|b| match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'-' | b'_' | b'.' | b'~' => {
                (b as char).to_string()
            }
            _ => format!("%{b:02X}"),
        })
        .collect()
}

/// Sends `POST path` with a body of `len` bytes the way Python's urllib does: the whole body is written
/// before anything is read. Returns the response's status line.
async fn post_whole_body_then_read(base: &str, path: &str, len: usize) -> String {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let addr = base.trim_start_matches("http://");
    let mut stream = tokio::net::TcpStream::connect(addr).await.unwrap();
    let head = format!(
        "POST {path} HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/json\r\nContent-Length: {len}\r\nConnection: close\r\n\r\n"
    );
    stream.write_all(head.as_bytes()).await.unwrap();
    stream
        .write_all(&vec![b' '; len])
        .await
        .expect("the server reads the body instead of resetting the connection");
    let mut response = Vec::new();
    stream
        .read_to_end(&mut response)
        .await
        .expect("the answer arrives");
    let text = String::from_utf8_lossy(&response);
    text.lines().next().unwrap_or_default().to_string()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_oversized_body_gets_its_413_even_when_the_client_writes_it_all_first() {
    let app = spawn_app_with(
        clausal::hub::HubOptions::default(),
        clausal::api::ApiOptions {
            max_body_bytes: 16 << 10,
            max_import_bytes: 64 << 10,
            ..Default::default()
        },
    )
    .await;
    let status = post_whole_body_then_read(&app.base, "/v1/agents", 4 << 20).await;
    assert!(status.contains("413"), "{status}");
    // Import has its own limit: above the general one is read, above its own is refused.
    let status = post_whole_body_then_read(&app.base, "/v1/agents/import", 32 << 10).await;
    assert!(status.contains("422"), "{status}");
    let status = post_whole_body_then_read(&app.base, "/v1/agents/import", 128 << 10).await;
    assert!(status.contains("413"), "{status}");
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn metrics_need_the_api_token_or_their_own_unless_public() {
    let metrics_status = |app: &TestApp, token: Option<&'static str>| {
        let mut request = app.http.get(format!("{}/metrics", app.base));
        if let Some(token) = token {
            request = request.bearer_auth(token);
        }
        async move { request.send().await.unwrap().status().as_u16() }
    };
    let guarded = spawn_app_with(
        clausal::hub::HubOptions::default(),
        clausal::api::ApiOptions {
            token: Some(TOKEN.into()),
            metrics_token: Some("scrape".into()),
            ..Default::default()
        },
    )
    .await;
    assert_eq!(metrics_status(&guarded, None).await, 401);
    assert_eq!(metrics_status(&guarded, Some("wrong")).await, 401);
    assert_eq!(metrics_status(&guarded, Some(TOKEN)).await, 200);
    assert_eq!(metrics_status(&guarded, Some("scrape")).await, 200);
    // The scraper's token opens nothing else.
    let (status, _) = guarded
        .http
        .get(format!("{}/v1/agents", guarded.base))
        .bearer_auth("scrape")
        .send()
        .await
        .map(|r| (r.status().as_u16(), ()))
        .unwrap();
    assert_eq!(status, 401);
    guarded.stop().await;
    let public = spawn_app_with(
        clausal::hub::HubOptions::default(),
        clausal::api::ApiOptions {
            token: Some(TOKEN.into()),
            public_metrics: true,
            ..Default::default()
        },
    )
    .await;
    assert_eq!(metrics_status(&public, None).await, 200);
    let (status, _) = public.get("/v1/agents").await;
    assert_eq!(status, 401, "public metrics leave the API guarded");
    public.stop().await;
}
