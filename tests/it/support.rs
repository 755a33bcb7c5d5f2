//! Helpers shared by the integration tests: test-data paths and running the `clausal` binary.

use std::path::PathBuf;
use std::process::{Command, Output, Stdio};

/// A file under `tests/data/`.
pub fn data_path(relative: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(relative)
}

/// Reads and parses a JSON file under `tests/data/`.
pub fn read_json(relative: &str) -> serde_json::Value {
    let text = std::fs::read_to_string(data_path(relative)).expect("test data file exists");
    serde_json::from_str(&text).expect("test data is valid JSON")
}

/// Reads a JSON-lines file under `tests/data/`.
pub fn read_jsonl(relative: &str) -> Vec<serde_json::Value> {
    let text = std::fs::read_to_string(data_path(relative)).expect("test data file exists");
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| serde_json::from_str(l).expect("each line is valid JSON"))
        .collect()
}

/// Runs the `clausal` binary with arguments and optional stdin, and waits for it.
pub fn clausal(args: &[&str], stdin: Option<&str>) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_clausal"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("clausal binary starts");
    {
        use std::io::Write;
        let mut pipe = child.stdin.take().expect("stdin is piped");
        if let Some(text) = stdin {
            pipe.write_all(text.as_bytes())
                .expect("stdin accepts input");
        }
    }
    child.wait_with_output().expect("clausal binary finishes")
}

/// Parses a command's stdout as JSON lines.
pub fn stdout_json_lines(output: &Output) -> Vec<serde_json::Value> {
    String::from_utf8_lossy(&output.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).expect("stdout line is JSON"))
        .collect()
}

/// A server running in this process on a free port, for tests over real sockets.
pub struct TestApp {
    /// `http://127.0.0.1:PORT`.
    pub base: String,
    /// `ws://127.0.0.1:PORT`.
    pub ws_base: String,
    /// The hub behind it.
    pub hub: clausal::hub::Hub,
    /// Cancelling it shuts the server down.
    pub shutdown: tokio_util::sync::CancellationToken,
    /// The server task; finishes after shutdown (trainers parked, store closed).
    pub server: tokio::task::JoinHandle<std::io::Result<()>>,
    /// An HTTP client.
    pub http: reqwest::Client,
}

/// Starts a server with these hub and API options on 127.0.0.1:0.
pub async fn spawn_app_with(
    hub_options: clausal::hub::HubOptions,
    api_options: clausal::api::ApiOptions,
) -> TestApp {
    let config = clausal::ServerConfig {
        hub: hub_options,
        api: api_options,
        ..Default::default()
    };
    spawn_server(config).await.0
}

/// Opens a server through the one startup path `clausal serve` uses and serves it on 127.0.0.1:0.
async fn spawn_server(
    config: clausal::ServerConfig,
) -> (TestApp, Option<std::sync::Arc<clausal::store::Store>>) {
    let (server, failures) =
        tokio::task::spawn_blocking(move || clausal::server::Server::open(config))
            .await
            .expect("server opens")
            .expect("server opens");
    assert!(
        failures.is_empty(),
        "every stored agent restores: {failures:?}"
    );
    let hub = server.hub().clone();
    let store = server.store().cloned();
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .expect("bind");
    let addr = listener.local_addr().expect("local addr");
    let shutdown = tokio_util::sync::CancellationToken::new();
    let server = tokio::spawn(server.run(listener, shutdown.clone().cancelled_owned()));
    let app = TestApp {
        base: format!("http://{addr}"),
        ws_base: format!("ws://{addr}"),
        hub,
        shutdown,
        server,
        http: reqwest::Client::new(),
    };
    (app, store)
}

/// Starts a server with default options (2 workers).
pub async fn spawn_app() -> TestApp {
    spawn_app_with(
        clausal::hub::HubOptions {
            workers: 2,
            ..Default::default()
        },
        clausal::api::ApiOptions::default(),
    )
    .await
}

impl TestApp {
    /// Sends `method path` (with a JSON body when given); returns status and JSON body (Null when
    /// empty).
    async fn request(
        &self,
        method: reqwest::Method,
        path: &str,
        body: Option<serde_json::Value>,
    ) -> (u16, serde_json::Value) {
        let mut request = self.http.request(method, format!("{}{path}", self.base));
        if let Some(body) = body {
            request = request.json(&body);
        }
        Self::parse(request.send().await.expect("request")).await
    }

    /// The `/metrics` page as text.
    pub async fn metrics(&self) -> String {
        let response = self.http.get(format!("{}/metrics", self.base)).send().await;
        response.unwrap().text().await.unwrap()
    }

    /// `GET path`.
    pub async fn get(&self, path: &str) -> (u16, serde_json::Value) {
        self.request(reqwest::Method::GET, path, None).await
    }

    /// `POST path` with a JSON body.
    pub async fn post(&self, path: &str, body: serde_json::Value) -> (u16, serde_json::Value) {
        self.request(reqwest::Method::POST, path, Some(body)).await
    }

    /// `DELETE path`.
    pub async fn delete(&self, path: &str) -> (u16, serde_json::Value) {
        self.request(reqwest::Method::DELETE, path, None).await
    }

    async fn parse(response: reqwest::Response) -> (u16, serde_json::Value) {
        let status = response.status().as_u16();
        let text = response.text().await.expect("body");
        let body = if text.is_empty() {
            serde_json::Value::Null
        } else {
            serde_json::from_str(&text).unwrap_or(serde_json::Value::String(text))
        };
        (status, body)
    }

    /// Creates an agent from a body and returns its id (checking that `Location` names it).
    pub async fn create(&self, body: serde_json::Value) -> String {
        let response = self
            .http
            .post(format!("{}/v1/agents", self.base))
            .json(&body)
            .send()
            .await
            .expect("request");
        let location = response.headers().get("location").cloned();
        let (status, agent) = Self::parse(response).await;
        assert_eq!(status, 201, "{agent}");
        let id = agent["id"].as_str().expect("an id").to_string();
        assert_eq!(
            location.as_ref().and_then(|l| l.to_str().ok()),
            Some(format!("/v1/agents/{id}").as_str()),
            "a 201 names the new agent in Location"
        );
        id
    }

    /// Exports agent `id` and imports the file; returns the copy's id.
    pub async fn export_import(&self, id: &str) -> String {
        let file = reqwest::get(format!("{}/v1/agents/{id}/export", self.base))
            .await
            .unwrap()
            .bytes()
            .await
            .unwrap();
        let imported: serde_json::Value = self
            .http
            .post(format!("{}/v1/agents/import", self.base))
            .body(file)
            .send()
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        imported["id"]
            .as_str()
            .unwrap_or_else(|| panic!("{imported}"))
            .to_string()
    }

    /// Stops the server and its trainers.
    pub async fn stop(self) {
        self.shutdown.cancel();
        self.server.await.expect("server task").expect("server ran");
    }
}

/// A small, fast Tsetlin-machine agent body for tests.
pub fn small_agent(name: &str) -> serde_json::Value {
    serde_json::json!({
        "name": name,
        "preset": "cartpole-tm",
        "config": {"approximator": {"tm": {"clauses": 40, "T": 80}, "value": {"clauses": 40, "T": 80}}, "training": {"learning_starts": 100}}
    })
}

/// A fresh, empty directory under the system temp dir, removed when dropped.
pub struct TempDir(pub PathBuf);

impl TempDir {
    /// A new directory named after `label`.
    pub fn new(label: &str) -> Self {
        use std::sync::atomic::{AtomicU32, Ordering};
        static COUNTER: AtomicU32 = AtomicU32::new(0);
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let dir = std::env::temp_dir().join(format!("clausal-{label}-{}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("temp dir");
        Self(dir)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A server backed by a store in `data_dir`, restoring what the store holds.
pub async fn spawn_persistent_app(
    data_dir: &std::path::Path,
    hub_options: clausal::hub::HubOptions,
) -> (TestApp, std::sync::Arc<clausal::store::Store>) {
    let config = clausal::ServerConfig {
        hub: hub_options,
        data_dir: Some(data_dir.to_path_buf()),
        ..Default::default()
    };
    let (app, store) = spawn_server(config).await;
    (app, store.expect("a server with a data dir has a store"))
}

/// A `clausal serve` child process on a port the system chose; killed when dropped, so a failed
/// assertion leaves no server running.
pub struct ServerProcess {
    /// The process (`None` once waited for).
    pub child: Option<std::process::Child>,
    /// `http://127.0.0.1:PORT`.
    pub base: String,
}

impl ServerProcess {
    /// The file in the server's folder that its log goes to.
    pub const LOG: &'static str = "server-stderr.log";

    /// Starts `clausal serve --addr 127.0.0.1:0` with `args`, in `dir`, and reads the address it
    /// printed (its listener is bound then: requests wait in its backlog until it serves). Its log
    /// (stderr) is appended to [`Self::LOG`] in `dir`.
    pub fn start(dir: &std::path::Path, args: &[&std::ffi::OsStr]) -> Self {
        use std::io::BufRead;
        let log = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(dir.join(Self::LOG))
            .expect("the server's log file opens");
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_clausal"))
            .args(["serve", "--addr", "127.0.0.1:0"])
            .args(args)
            .current_dir(dir)
            .stdout(std::process::Stdio::piped())
            .stderr(log)
            .spawn()
            .expect("clausal serve starts");
        let stdout = child.stdout.take().expect("piped stdout");
        let mut line = String::new();
        let mut process = Self {
            child: Some(child),
            base: String::new(),
        };
        std::io::BufReader::new(stdout)
            .read_line(&mut line)
            .expect("the server prints its address");
        process.base = line
            .trim()
            .strip_prefix("listening on ")
            .unwrap_or_else(|| panic!("unexpected first line {line:?}"))
            .to_string();
        process
    }

    /// The child process.
    pub fn child(&mut self) -> &mut std::process::Child {
        self.child.as_mut().expect("the server is running")
    }

    /// Waits for the process to exit; its status.
    pub fn wait(&mut self) -> std::process::ExitStatus {
        let status = self.child().wait().expect("wait");
        self.child = None;
        status
    }
}

impl Drop for ServerProcess {
    fn drop(&mut self) {
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// Waits (on the agent's condition variable, no polling) until its status is `status`.
pub async fn wait_for_status(app: &TestApp, id: &str, status: &str) {
    let agent = app.hub.get(id).unwrap();
    let wanted = status.to_string();
    let state = tokio::task::spawn_blocking(move || {
        agent.wait_until(std::time::Duration::from_secs(120), |s| {
            s.status.name() == wanted
        })
    })
    .await
    .unwrap();
    assert_eq!(state.status.name(), status, "agent {id}");
}

/// Sends SIGTERM to a child process (a server shuts down gracefully on it).
pub fn send_sigterm(child: &std::process::Child) {
    let status = std::process::Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
}

/// An embedded environment's description from a `GET /v1/environments` page, as a remote
/// declaration (the same spaces, limit, threshold, win rule and reward).
pub fn remote_declaration(environments: &serde_json::Value, name: &str) -> serde_json::Value {
    let spec = environments["items"]
        .as_array()
        .expect("a page of environments")
        .iter()
        .find(|s| s["name"] == name)
        .unwrap_or_else(|| panic!("{name} is embedded"));
    serde_json::json!({
        "observations": spec["observations"],
        "actions": spec["actions"],
        "max_episode_steps": spec["max_episode_steps"],
        "solved_threshold": spec["solved_threshold"],
        "win": spec["win"],
        "reward_per_step": spec["reward_per_step"],
    })
}
