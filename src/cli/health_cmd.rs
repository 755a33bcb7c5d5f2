//! `clausal health`: exits 0 when a server answers `GET /v1/health` with 200 (for container health
//! checks, without curl in the image).

use std::time::Duration;

use clap::Args;

use super::CliError;
use super::http;

#[derive(Debug, Args)]
pub struct HealthArgs {
    /// The server's address; the address a server listens on works too (`0.0.0.0:8080` is asked on
    /// loopback), so a container's health check reads the same CLAUSAL_ADDR as `clausal serve`.
    #[arg(long, env = "CLAUSAL_ADDR", default_value = "127.0.0.1:8080")]
    addr: String,
}

pub fn run(args: HealthArgs) -> Result<(), CliError> {
    let authority = loopback_if_unspecified(http::authority(&args.addr)?);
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

/// `0.0.0.0:port` (every interface, as a server listens) becomes `127.0.0.1:port`, and `[::]:port`
/// becomes `[::1]:port`; any other authority is kept.
fn loopback_if_unspecified(authority: String) -> String {
    match authority.parse::<std::net::SocketAddr>() {
        Ok(addr) if addr.ip().is_unspecified() => {
            let loopback: std::net::IpAddr = if addr.is_ipv4() {
                std::net::Ipv4Addr::LOCALHOST.into()
            } else {
                std::net::Ipv6Addr::LOCALHOST.into()
            };
            std::net::SocketAddr::new(loopback, addr.port()).to_string()
        }
        _ => authority,
    }
}

#[cfg(test)]
mod tests {
    use super::loopback_if_unspecified;

    #[test]
    fn an_unspecified_listen_address_is_asked_on_loopback() {
        assert_eq!(
            loopback_if_unspecified("0.0.0.0:8080".into()),
            "127.0.0.1:8080"
        );
        assert_eq!(loopback_if_unspecified("[::]:9".into()), "[::1]:9");
        assert_eq!(loopback_if_unspecified("10.0.0.2:80".into()), "10.0.0.2:80");
        assert_eq!(
            loopback_if_unspecified("localhost:80".into()),
            "localhost:80"
        );
    }
}
