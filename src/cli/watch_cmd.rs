//! `clausal watch`: prints a server's live events (one JSON object per line) from its WebSocket stream,
//! so the stream can be watched from a terminal without another WebSocket client.

use clap::Args;
use futures_util::StreamExt;
use tokio_tungstenite::tungstenite::Message;
use tokio_tungstenite::tungstenite::client::IntoClientRequest;

use super::CliError;

#[derive(Debug, Args)]
pub struct WatchArgs {
    /// The server's address.
    #[arg(long, default_value = "127.0.0.1:8080")]
    addr: String,
    /// Only this agent's events.
    #[arg(long)]
    agent: Option<String>,
    /// Only events of these types (comma separated: episode,evaluation,status,clauses,lagged).
    #[arg(long, value_delimiter = ',')]
    types: Vec<String>,
    /// Bearer token of a protected server.
    #[arg(long, env = "CLAUSAL_TOKEN", hide_env_values = true)]
    token: Option<String>,
}

pub fn run(args: WatchArgs) -> Result<(), CliError> {
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    runtime.block_on(watch(args))
}

async fn watch(args: WatchArgs) -> Result<(), CliError> {
    let path = match &args.agent {
        Some(id) => format!("/v1/agents/{id}/stream"),
        None => "/v1/stream".to_string(),
    };
    let url = format!("ws://{}{path}", args.addr);
    let mut request = url
        .as_str()
        .into_client_request()
        .map_err(|e| format!("bad address {url}: {e}"))?;
    if let Some(token) = &args.token {
        let value = format!("Bearer {token}")
            .parse()
            .map_err(|_| "the token is not a valid header value".to_string())?;
        request.headers_mut().insert("authorization", value);
    }
    let (mut socket, _) = tokio_tungstenite::connect_async(request)
        .await
        .map_err(|e| format!("cannot connect to ws://{}{path}: {e}", args.addr))?;
    while let Some(message) = socket.next().await {
        match message? {
            Message::Text(text) => {
                let wanted = args.types.is_empty()
                    || serde_json::from_str::<serde_json::Value>(&text)
                        .ok()
                        .and_then(|v| {
                            v["type"]
                                .as_str()
                                .map(|t| args.types.iter().any(|w| w == t))
                        })
                        .unwrap_or(false);
                if wanted {
                    println!("{text}");
                }
            }
            Message::Close(frame) => {
                eprintln!(
                    "stream closed{}",
                    frame.map(|f| format!(": {}", f.reason)).unwrap_or_default()
                );
                break;
            }
            _ => {}
        }
    }
    Ok(())
}
