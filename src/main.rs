//! The `sdmc-codesign` binary: `serve` (the default) runs the service, `openapi` prints its spec,
//! and one command per operation answers a request file without a server (see `--help`).

use std::process::ExitCode;

use anyhow::Context;
use sdmc_codesign::cli::{self, Command};
use sdmc_codesign::config::{Settings, parse_addr};
use sdmc_codesign::http::{self, AppState, openapi};
use tracing_subscriber::EnvFilter;

fn main() -> anyhow::Result<ExitCode> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match cli::parse_args(&args).map_err(anyhow::Error::msg)? {
        Command::Help => println!("{}", cli::usage()),
        Command::Version => println!("sdmc-codesign {}", env!("CARGO_PKG_VERSION")),
        Command::OpenApi => println!("{}", openapi().to_pretty_json()?),
        Command::OneShot(one) => {
            let settings = Settings::from_env()?;
            return Ok(cli::run_oneshot(&one, &settings));
        }
        Command::Serve(addr) => {
            let mut settings = Settings::from_env()?;
            if let Some(addr) = addr {
                settings.addr = parse_addr(&addr).map_err(anyhow::Error::msg)?;
            }
            run_service(settings)?;
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn run_service(settings: Settings) -> anyhow::Result<()> {
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("info"));
    if settings.log_json {
        tracing_subscriber::fmt()
            .json()
            .with_env_filter(filter)
            .init();
    } else {
        tracing_subscriber::fmt().with_env_filter(filter).init();
    }
    let runtime = tokio::runtime::Runtime::new().context("starting the async runtime")?;
    let served = runtime.block_on(async move {
        let listener = tokio::net::TcpListener::bind(settings.addr)
            .await
            .with_context(|| format!("binding {}", settings.addr))?;
        tracing::info!(addr = %listener.local_addr()?, "listening");
        let state = AppState::new(settings);
        http::start_jobs(&state).map_err(anyhow::Error::msg)?;
        http::serve(listener, state, shutdown_signal())
            .await
            .context("serving")
    });
    // Solves still running on the computation threads have been cancelled with their requests;
    // do not wait for them to notice (the process ends with them).
    runtime.shutdown_timeout(std::time::Duration::from_millis(100));
    served
}

/// Resolves on Ctrl-C or SIGTERM.
async fn shutdown_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        () = ctrl_c => {},
        () = term => {},
    }
}
