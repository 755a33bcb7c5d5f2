//! `clausal health`: exits 0 when a server answers `GET /v1/health` with 200 (for container health
//! checks, without curl in the image).

use std::time::Duration;

use clap::Args;

use super::CliError;
use super::http;

#[derive(Debug, Args)]
pub struct HealthArgs {
    /// The server's address.
    #[arg(long, default_value = "127.0.0.1:8080")]
    addr: String,
}

pub fn run(args: HealthArgs) -> Result<(), CliError> {
    let authority = http::authority(&args.addr)?;
    let response = http::request(
        &authority,
        "GET",
        "/v1/health",
        None,
        None,
        Duration::from_secs(2),
    )?;
    if response.status == 200 {
        println!("{}", response.body);
        Ok(())
    } else {
        Err(format!("unhealthy: status {}", response.status).into())
    }
}
