//! `clausal health`: exits 0 when a server answers `GET /v1/health` with 200 (for container health
//! checks, without curl in the image).

use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::Duration;

use clap::Args;

use super::CliError;

#[derive(Debug, Args)]
pub struct HealthArgs {
    /// The server's address.
    #[arg(long, default_value = "127.0.0.1:8080")]
    addr: String,
}

pub fn run(args: HealthArgs) -> Result<(), CliError> {
    let addr = args
        .addr
        .parse()
        .map_err(|e| format!("invalid address {:?}: {e}", args.addr))?;
    let mut stream = TcpStream::connect_timeout(&addr, Duration::from_secs(2))?;
    stream.set_read_timeout(Some(Duration::from_secs(2)))?;
    write!(
        stream,
        "GET /v1/health HTTP/1.1\r\nHost: {}\r\nConnection: close\r\n\r\n",
        args.addr
    )?;
    let mut response = String::new();
    stream.read_to_string(&mut response)?;
    if response.starts_with("HTTP/1.1 200") {
        println!("{}", response.split("\r\n\r\n").nth(1).unwrap_or(""));
        Ok(())
    } else {
        Err(format!(
            "unhealthy: {}",
            response.lines().next().unwrap_or("no response")
        )
        .into())
    }
}
