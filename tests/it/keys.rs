//! Scoped API keys through a real `clausal serve --token`: every route × every action allowed or
//! refused as the scope table says, live and after a restart; agent patterns hide what a key does not
//! reach; revoked and expired keys are refused and their streams close; limits; the audit trail;
//! and no secret anywhere but the one answer that made it.

use std::ffi::OsStr;
use std::time::Duration;

use clausal::api::scopes::{Need, SCOPES};
use clausal::hub::access::scope::Action;
use futures_util::StreamExt;
use reqwest::Method;
use serde_json::{Value, json};
use tokio_tungstenite::tungstenite::Message;

use crate::support::{ServerProcess, TempDir, remote_declaration, send_sigterm, small_agent};

const MASTER: &str = "master-token-for-tests";

/// A server process and an HTTP client for it.
struct Server {
    process: ServerProcess,
    http: reqwest::Client,
}

impl Server {
    fn start(dir: &TempDir) -> Self {
        let args: Vec<&OsStr> = ["--token", MASTER, "--data-dir", "data", "--workers", "1"]
            .iter()
            .map(OsStr::new)
            .collect();
        Self {
            process: ServerProcess::start(&dir.0, &args),
            http: reqwest::Client::new(),
        }
    }

    /// Stops the server gracefully (everything stored).
    fn stop(mut self) {
        send_sigterm(self.process.child());
        assert!(self.process.wait().success());
    }

    async fn call(
        &self,
        token: &str,
        method: Method,
        path: &str,
        body: Option<Value>,
    ) -> (u16, Value, reqwest::header::HeaderMap) {
        let mut request = self
            .http
            .request(method, format!("{}{path}", self.process.base))
            .bearer_auth(token);
        if let Some(body) = body {
            request = request.json(&body);
        }
        let response = request.send().await.expect("the server answers");
        let status = response.status().as_u16();
        let headers = response.headers().clone();
        let text = response.text().await.unwrap_or_default();
        (
            status,
            serde_json::from_str(&text).unwrap_or(Value::Null),
            headers,
        )
    }

    async fn master(&self, method: Method, path: &str, body: Option<Value>) -> (u16, Value) {
        let (status, body, _) = self.call(MASTER, method, path, body).await;
        (status, body)
    }

    /// Makes a key with the master token; its id and token.
    async fn key(&self, body: Value) -> (String, String) {
        let (status, key) = self.master(Method::POST, "/v1/keys", Some(body)).await;
        assert_eq!(status, 201, "{key}");
        (
            key["id"].as_str().unwrap().to_string(),
            key["token"].as_str().unwrap().to_string(),
        )
    }

    fn ws_url(&self, path: &str, token: &str) -> String {
        format!(
            "{}{path}?token={token}",
            self.process.base.replacen("http://", "ws://", 1)
        )
    }
}

/// The path a table row is called at: a real agent for routes that change nothing (so the handler
/// runs on it), an unknown id for routes that change something (so nothing changes whoever calls).
fn path_for(route: &str, changes: bool, agent: &str) -> String {
    let id = if changes { "unknown-0" } else { agent };
    route.replace("{id}", id)
}

/// Whether a key granting only `action` may take a route needing `need`.
fn allowed(need: Need, action: Action) -> bool {
    match need {
        Need::Open | Need::AnyKey => true,
        Need::Action(needed) => needed == action,
    }
}

/// Calls every route with every single-action key and checks each answer against the table.
async fn check_table(server: &Server, keys: &[(Action, String)], agent: &str) {
    for scope in SCOPES {
        let path = path_for(scope.route, scope.changes, agent);
        // A body that fits no route's schema: a route that lets the key in refuses it as input, so
        // nothing is made.
        let body = (scope.method == Method::POST || scope.method == Method::PATCH)
            .then(|| json!({"not_a_field": true}));
        for (action, token) in keys {
            let (status, answer, _) = server
                .call(token, scope.method.clone(), &path, body.clone())
                .await;
            let row = format!("{} {} with {action}", scope.method, scope.route);
            if allowed(scope.need, *action) {
                assert!(
                    status != 401 && status != 403,
                    "{row}: allowed, got {status} {answer}"
                );
            } else {
                assert_eq!(status, 403, "{row}: refused, got {answer}");
                assert_eq!(answer["error"]["code"], "forbidden", "{row}");
            }
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_route_allows_exactly_the_actions_the_scope_table_names_live_and_after_a_restart() {
    let dir = TempDir::new("keys-table");
    let server = Server::start(&dir);
    let (status, agent) = server
        .master(Method::POST, "/v1/agents", Some(small_agent("table")))
        .await;
    assert_eq!(status, 201, "{agent}");
    let agent = agent["id"].as_str().unwrap().to_string();
    let mut keys = Vec::new();
    for action in Action::ALL {
        let (_, token) = server
            .key(json!({"name": action.as_str(), "actions": [action.as_str()], "agents": ["*"]}))
            .await;
        keys.push((action, token));
    }
    check_table(&server, &keys, &agent).await;
    // The agent is untouched by all of it.
    let (status, view) = server
        .master(Method::GET, &format!("/v1/agents/{agent}"), None)
        .await;
    assert_eq!((status, view["status"].as_str()), (200, Some("created")));
    server.stop();

    let server = Server::start(&dir);
    check_table(&server, &keys, &agent).await;
    server.stop();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_key_sees_only_the_agents_its_patterns_reach_and_makes_only_those() {
    let dir = TempDir::new("keys-patterns");
    let server = Server::start(&dir);
    let mut ids = Vec::new();
    for name in ["team-a-one", "team-b-one"] {
        let (status, agent) = server
            .master(Method::POST, "/v1/agents", Some(small_agent(name)))
            .await;
        assert_eq!(status, 201);
        ids.push(agent["id"].as_str().unwrap().to_string());
    }
    let (key_id, token) = server
        .key(json!({"name": "team a", "actions": ["agents.*"], "agents": ["team-a-*"]}))
        .await;
    let (status, list, _) = server.call(&token, Method::GET, "/v1/agents", None).await;
    assert_eq!(status, 200);
    let names: Vec<&str> = list["items"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["team-a-one"]);
    // Another team's agent is not found, exactly as an agent that does not exist.
    let (status, other, _) = server
        .call(&token, Method::GET, &format!("/v1/agents/{}", ids[1]), None)
        .await;
    let (_, missing, _) = server
        .call(&token, Method::GET, "/v1/agents/00000000", None)
        .await;
    assert_eq!(status, 404);
    assert_eq!(other["error"]["code"], missing["error"]["code"]);
    let (status, _, _) = server
        .call(
            &token,
            Method::DELETE,
            &format!("/v1/agents/{}", ids[1]),
            None,
        )
        .await;
    assert_eq!(status, 404, "nor deleted");
    // Creates must carry a name the patterns reach.
    let unnamed = json!({"preset": "cartpole-tm"});
    for body in [unnamed, small_agent("team-b-two")] {
        let (status, answer, _) = server
            .call(&token, Method::POST, "/v1/agents", Some(body))
            .await;
        assert_eq!(status, 403, "{answer}");
        assert_eq!(answer["error"]["field"], "name");
    }
    let (status, made, _) = server
        .call(
            &token,
            Method::POST,
            "/v1/agents",
            Some(small_agent("team-a-two")),
        )
        .await;
    assert_eq!(status, 201, "{made}");
    assert_eq!(made["created_by"], key_id.as_str());
    // The master sees all three, and the audit trail knows who made what.
    let (_, all) = server.master(Method::GET, "/v1/agents", None).await;
    assert_eq!(all["items"].as_array().unwrap().len(), 3);
    let (status, audit) = server
        .master(Method::GET, &format!("/v1/audit?key={key_id}"), None)
        .await;
    assert_eq!(status, 200, "{audit}");
    let outcomes: Vec<(&str, &str, u64)> = audit["items"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| {
            (
                e["method"].as_str().unwrap(),
                e["outcome"].as_str().unwrap(),
                e["status"].as_u64().unwrap(),
            )
        })
        .collect();
    assert_eq!(
        outcomes,
        [
            ("DELETE", "refused", 404),
            ("POST", "refused", 403),
            ("POST", "refused", 403),
            ("POST", "ok", 201),
        ]
    );
    let entries = audit["items"].as_array().unwrap();
    assert_eq!(entries[0]["resource"], ids[1].as_str(), "the path's agent");
    assert_eq!(entries[3]["resource"], made["id"], "what the create made");
    assert_eq!(entries[3]["key_name"], "team a");
    server.stop();
    // The trail survives a restart.
    let server = Server::start(&dir);
    let (_, again) = server
        .master(Method::GET, &format!("/v1/audit?key={key_id}"), None)
        .await;
    assert_eq!(again["items"], audit["items"]);
    server.stop();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_revoked_key_is_refused_at_its_next_request_and_its_stream_closes_with_4403() {
    let dir = TempDir::new("keys-revoke");
    let server = Server::start(&dir);
    let (key_id, token) = server
        .key(json!({"name": "watcher", "actions": ["agents.read"], "agents": ["*"]}))
        .await;
    let (mut stream, _) = tokio_tungstenite::connect_async(server.ws_url("/v1/stream", &token))
        .await
        .expect("the stream opens with the key");
    let (status, _) = server
        .master(Method::DELETE, &format!("/v1/keys/{key_id}"), None)
        .await;
    assert_eq!(status, 204);
    assert_eq!(close_code(&mut stream).await, Some(4403));
    let (status, answer, _) = server.call(&token, Method::GET, "/v1/agents", None).await;
    assert_eq!(status, 401);
    assert!(
        answer["error"]["message"]
            .as_str()
            .unwrap()
            .contains("revoked")
    );
    let (_, listed) = server
        .master(Method::GET, &format!("/v1/keys/{key_id}"), None)
        .await;
    assert_eq!(listed["status"], "revoked");
    server.stop();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_expiring_key_closes_its_stream_with_4401_when_its_time_comes() {
    let dir = TempDir::new("keys-expire");
    let server = Server::start(&dir);
    let expires = clausal::timestamp::Timestamp::from_unix_seconds(
        clausal::timestamp::Timestamp::now().unix_seconds() + 5.0,
    );
    let (_, token) = server
        .key(json!({"name": "brief", "actions": ["agents.read"], "agents": ["*"], "expires_at": expires}))
        .await;
    let (mut stream, _) = tokio_tungstenite::connect_async(server.ws_url("/v1/stream", &token))
        .await
        .expect("the stream opens before the expiry");
    assert_eq!(close_code(&mut stream).await, Some(4401));
    let (status, answer, _) = server.call(&token, Method::GET, "/v1/agents", None).await;
    assert_eq!(status, 401);
    assert!(
        answer["error"]["message"]
            .as_str()
            .unwrap()
            .contains("expired")
    );
    server.stop();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn limits_refuse_agents_past_max_agents_and_requests_past_the_rate() {
    let dir = TempDir::new("keys-limits");
    let server = Server::start(&dir);
    let (_, maker) = server
        .key(
            json!({"name": "maker", "actions": ["agents.write"], "agents": ["*"], "max_agents": 1}),
        )
        .await;
    let (first, _, _) = server
        .call(&maker, Method::POST, "/v1/agents", Some(small_agent("one")))
        .await;
    let (second, answer, _) = server
        .call(&maker, Method::POST, "/v1/agents", Some(small_agent("two")))
        .await;
    assert_eq!((first, second), (201, 429), "{answer}");
    assert_eq!(answer["error"]["code"], "key_limit_reached");
    let (_, reader) = server
        .key(json!({"name": "slow", "actions": ["agents.read"], "agents": ["*"], "requests_per_minute": 3}))
        .await;
    for _ in 0..3 {
        let (status, _, _) = server.call(&reader, Method::GET, "/v1/agents", None).await;
        assert_eq!(status, 200);
    }
    let (status, answer, headers) = server.call(&reader, Method::GET, "/v1/agents", None).await;
    assert_eq!(status, 429, "{answer}");
    assert_eq!(answer["error"]["code"], "rate_limited");
    let wait: u64 = headers["retry-after"].to_str().unwrap().parse().unwrap();
    assert!((1..=20).contains(&wait), "{wait}");
    server.stop();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_keys_are_422_naming_the_field_and_make_nothing() {
    let dir = TempDir::new("keys-bad");
    let server = Server::start(&dir);
    let base = json!({"name": "k", "actions": ["agents.read"], "agents": ["*"]});
    let cases = [
        ("actions", json!({"actions": ["agents.fly"]})),
        ("actions", json!({"actions": []})),
        ("agents", json!({"agents": [""]})),
        ("agents", json!({"agents": []})),
        ("expires_at", json!({"expires_at": "2001-01-01T00:00:00Z"})),
        ("expires_at", json!({"expires_at": "soon"})),
        ("requests_per_minute", json!({"requests_per_minute": 0})),
    ];
    for (field, change) in cases {
        let mut body = base.clone();
        for (k, v) in change.as_object().unwrap() {
            body[k] = v.clone();
        }
        let (status, answer) = server.master(Method::POST, "/v1/keys", Some(body)).await;
        assert_eq!(status, 422, "{field}: {answer}");
        let named = answer["error"]["field"].as_str().unwrap_or_default();
        assert!(named.starts_with(field), "{field}: {answer}");
    }
    let (_, keys) = server.master(Method::GET, "/v1/keys", None).await;
    assert_eq!(keys["items"], json!([]));
    server.stop();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_secret_is_in_the_answer_that_made_it_and_nowhere_else() {
    let dir = TempDir::new("keys-secret");
    let server = Server::start(&dir);
    let (key_id, token) = server
        .key(json!({"name": "robot", "actions": ["agents.*", "metrics.read"], "agents": ["*"]}))
        .await;
    let secret = token.split_once('.').unwrap().1.to_string();
    assert_eq!(secret.len(), 64);
    let mut seen = String::new();
    for path in [
        "/v1/keys".to_string(),
        format!("/v1/keys/{key_id}"),
        "/v1/audit".to_string(),
    ] {
        seen.push_str(&server.master(Method::GET, &path, None).await.1.to_string());
    }
    let (_, made, _) = server
        .call(
            &token,
            Method::POST,
            "/v1/agents",
            Some(small_agent("robot")),
        )
        .await;
    seen.push_str(&made.to_string());
    let (_, renamed) = server
        .master(
            Method::PATCH,
            &format!("/v1/keys/{key_id}"),
            Some(json!({"name": "robot 2", "description": "acts"})),
        )
        .await;
    assert_eq!(renamed["name"], "robot 2");
    seen.push_str(&renamed.to_string());
    let metrics = server
        .http
        .get(format!("{}/metrics", server.process.base))
        .bearer_auth(&token)
        .send()
        .await
        .unwrap();
    assert_eq!(metrics.status(), 200);
    seen.push_str(&metrics.text().await.unwrap());
    assert!(!seen.contains(&secret));
    server.stop();
    for file in ["data/clausal.db", "data/clausal.db-wal", ServerProcess::LOG] {
        let path = dir.0.join(file);
        if let Ok(bytes) = std::fs::read(&path) {
            assert!(
                !bytes.windows(secret.len()).any(|w| w == secret.as_bytes()),
                "{file} holds the secret"
            );
        }
    }
    assert!(dir.0.join("data/clausal.db").exists());
}

/// The next close frame's code on a WebSocket (waiting for the event, at most a minute).
async fn close_code<S>(stream: &mut S) -> Option<u16>
where
    S: futures_util::Stream<Item = Result<Message, tokio_tungstenite::tungstenite::Error>> + Unpin,
{
    tokio::time::timeout(Duration::from_secs(60), async {
        while let Some(Ok(message)) = stream.next().await {
            if let Message::Close(frame) = message {
                return frame.map(|f| u16::from(f.code));
            }
        }
        None
    })
    .await
    .expect("the socket closes")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_remote_environment_needs_env_connect_and_its_socket_closes_when_the_key_is_revoked() {
    let dir = TempDir::new("keys-remote");
    let server = Server::start(&dir);
    let (_, environments) = server.master(Method::GET, "/v1/environments", None).await;
    let remote = remote_declaration(&environments, "CartPole-v1");
    let body = json!({"name": "bot-cartpole", "preset": "cartpole-tm",
                      "config": {"env": "CartPole-v1", "remote": remote}});
    let (status, agent) = server.master(Method::POST, "/v1/agents", Some(body)).await;
    assert_eq!(status, 201, "{agent}");
    let path = format!("/v1/agents/{}/env", agent["id"].as_str().unwrap());
    let (_, reader) = server
        .key(json!({"name": "reader", "actions": ["agents.read"], "agents": ["*"]}))
        .await;
    match tokio_tungstenite::connect_async(server.ws_url(&path, &reader)).await {
        Err(tokio_tungstenite::tungstenite::Error::Http(response)) => {
            assert_eq!(response.status().as_u16(), 403)
        }
        other => panic!("a key without env.connect must be refused, got {other:?}"),
    }
    let (robot_id, robot) = server
        .key(json!({"name": "robot", "actions": ["env.connect"], "agents": ["bot-*"]}))
        .await;
    let (mut socket, _) = tokio_tungstenite::connect_async(server.ws_url(&path, &robot))
        .await
        .expect("env.connect opens the environment socket");
    let hello = socket.next().await.unwrap().unwrap();
    assert!(hello.to_text().unwrap().contains("\"hello\""), "{hello:?}");
    let agent_id = agent["id"].as_str().unwrap();
    let (mut events, _) = tokio_tungstenite::connect_async(
        server.ws_url(&format!("/v1/agents/{agent_id}/stream"), MASTER),
    )
    .await
    .expect("the agent's stream opens");
    let (status, _) = server
        .master(Method::DELETE, &format!("/v1/keys/{robot_id}"), None)
        .await;
    assert_eq!(status, 204);
    assert_eq!(close_code(&mut socket).await, Some(4403));
    // For the agent it is a client that leaves: its stream says so, as for any client.
    tokio::time::timeout(Duration::from_secs(60), async {
        while let Some(Ok(message)) = events.next().await {
            let event: Value =
                serde_json::from_str(message.to_text().unwrap_or("null")).unwrap_or(Value::Null);
            if event["type"] == "remote" && event["connected"] == false {
                return;
            }
        }
        panic!("the stream ended before the client was gone");
    })
    .await
    .expect("the agent's client is gone");
    let (_, view) = server
        .master(Method::GET, &format!("/v1/agents/{agent_id}"), None)
        .await;
    assert_eq!(view["remote"]["connected"], false, "{view}");
    server.stop();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_event_stream_forwards_only_the_agents_a_key_reaches() {
    let dir = TempDir::new("keys-stream");
    let server = Server::start(&dir);
    let (_, token) = server
        .key(json!({"name": "team a", "actions": ["agents.read"], "agents": ["team-a-*"]}))
        .await;
    let (mut stream, _) = tokio_tungstenite::connect_async(server.ws_url("/v1/stream", &token))
        .await
        .expect("the stream opens");
    // Creating an agent publishes its status; the other team's comes first on the bus.
    let mut made = Vec::new();
    for name in ["team-b-one", "team-a-one"] {
        let (status, agent) = server
            .master(Method::POST, "/v1/agents", Some(small_agent(name)))
            .await;
        assert_eq!(status, 201);
        made.push(agent["id"].as_str().unwrap().to_string());
    }
    let first = tokio::time::timeout(Duration::from_secs(60), async {
        loop {
            if let Some(Ok(Message::Text(text))) = stream.next().await {
                return serde_json::from_str::<Value>(&text).unwrap();
            }
        }
    })
    .await
    .expect("an event arrives");
    assert_eq!(first["agent"], made[1].as_str(), "{first}");
    server.stop();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_key_at_its_max_training_jobs_starts_no_more() {
    let dir = TempDir::new("keys-jobs");
    let server = Server::start(&dir);
    let (_, trainer) = server
        .key(json!({"name": "trainer", "actions": ["agents.*"], "agents": ["*"], "max_training_jobs": 1}))
        .await;
    let mut ids = Vec::new();
    for name in ["first", "second"] {
        let (_, agent, _) = server
            .call(
                &trainer,
                Method::POST,
                "/v1/agents",
                Some(small_agent(name)),
            )
            .await;
        ids.push(agent["id"].as_str().unwrap().to_string());
    }
    let long = Some(json!({"episodes": 100000}));
    let train = |id: &str| format!("/v1/agents/{id}/train");
    let (status, _, _) = server
        .call(&trainer, Method::POST, &train(&ids[0]), long.clone())
        .await;
    assert_eq!(status, 202);
    let (status, answer, _) = server
        .call(&trainer, Method::POST, &train(&ids[1]), long.clone())
        .await;
    assert_eq!(status, 429, "{answer}");
    assert_eq!(answer["error"]["code"], "key_limit_reached");
    // Once the first job is stopped (its status event awaited) the key may start another.
    let (mut events, _) = tokio_tungstenite::connect_async(
        server.ws_url(&format!("/v1/agents/{}/stream", ids[0]), MASTER),
    )
    .await
    .expect("the agent's stream opens");
    let (status, _) = server
        .master(Method::POST, &format!("/v1/agents/{}/stop", ids[0]), None)
        .await;
    assert!(status == 202 || status == 200);
    tokio::time::timeout(Duration::from_secs(60), async {
        while let Some(Ok(message)) = events.next().await {
            let event: Value =
                serde_json::from_str(message.to_text().unwrap_or("null")).unwrap_or(Value::Null);
            if event["type"] == "status" && event["status"] == "stopped" {
                return;
            }
        }
        panic!("the stream ended before the agent stopped");
    })
    .await
    .expect("the first job stops");
    let (status, answer, _) = server
        .call(&trainer, Method::POST, &train(&ids[1]), long)
        .await;
    assert_eq!(status, 202, "{answer}");
    server.stop();
}
