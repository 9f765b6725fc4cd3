//! The server loop against real sockets on port 0: slow and half-open clients, a declared
//! oversized body, the connection cap, and a shutdown that ends whatever the clients do.

use std::time::Duration;

use sdmc_codesign::config::Settings;
use sdmc_codesign::http::{AppState, serve};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::oneshot;
use tokio::time::timeout;

/// A running server: its address, its state, and the switch that shuts it down.
struct Running {
    addr: std::net::SocketAddr,
    state: AppState,
    stop: oneshot::Sender<()>,
    done: tokio::task::JoinHandle<std::io::Result<()>>,
}

async fn start(settings: Settings) -> Running {
    let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let state = AppState::new(settings);
    let (stop, stopped) = oneshot::channel::<()>();
    let done = tokio::spawn(serve(listener, state.clone(), async {
        let _ = stopped.await;
    }));
    Running {
        addr,
        state,
        stop,
        done,
    }
}

/// Everything the server sends until it closes the connection, or `None` if it is still open
/// after `within`.
async fn read_to_close(stream: &mut TcpStream, within: Duration) -> Option<String> {
    let mut out = Vec::new();
    match timeout(within, stream.read_to_end(&mut out)).await {
        Ok(_) => Some(String::from_utf8_lossy(&out).into_owned()),
        Err(_) => None,
    }
}

/// The status line of the first response the server sends within `within`.
async fn status_line(stream: &mut TcpStream, within: Duration) -> Option<String> {
    let mut buf = vec![0u8; 4096];
    let n = timeout(within, stream.read(&mut buf)).await.ok()?.ok()?;
    let text = String::from_utf8_lossy(&buf[..n]).into_owned();
    text.lines().next().map(str::to_string)
}

fn quick() -> Settings {
    Settings {
        header_timeout_ms: 200,
        body_timeout_ms: 200,
        shutdown_grace_ms: 300,
        ..Settings::default()
    }
}

#[tokio::test]
async fn half_sent_headers_are_cut_off() {
    let server = start(quick()).await;
    let mut client = TcpStream::connect(server.addr).await.unwrap();
    client
        .write_all(b"POST /v1/mati HTTP/1.1\r\nHost: x\r\n")
        .await
        .unwrap();
    let answer = read_to_close(&mut client, Duration::from_secs(5)).await;
    assert!(answer.is_some(), "the connection is still open");
}

#[tokio::test]
async fn a_trickled_body_is_cut_off() {
    let server = start(quick()).await;
    let mut client = TcpStream::connect(server.addr).await.unwrap();
    client
        .write_all(b"POST /v1/mati HTTP/1.1\r\nHost: x\r\ncontent-type: application/json\r\ncontent-length: 100\r\n\r\n{\"L\": 1")
        .await
        .unwrap();
    let status = status_line(&mut client, Duration::from_secs(5)).await;
    assert_eq!(status.as_deref(), Some("HTTP/1.1 400 Bad Request"));
}

#[tokio::test]
async fn a_declared_oversized_body_gets_an_early_413() {
    let server = start(quick()).await;
    let mut client = TcpStream::connect(server.addr).await.unwrap();
    client
        .write_all(b"POST /v1/mati HTTP/1.1\r\nHost: x\r\ncontent-type: application/json\r\ncontent-length: 999999999\r\n\r\n")
        .await
        .unwrap();
    let status = status_line(&mut client, Duration::from_secs(2)).await;
    assert_eq!(status.as_deref(), Some("HTTP/1.1 413 Payload Too Large"));
}

#[tokio::test]
async fn connections_past_the_cap_wait_for_one_to_close() {
    let server = start(Settings {
        max_connections: 1,
        header_timeout_ms: 10_000,
        ..Settings::default()
    })
    .await;
    let holder = TcpStream::connect(server.addr).await.unwrap();
    let mut waiting = TcpStream::connect(server.addr).await.unwrap();
    waiting
        .write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")
        .await
        .unwrap();
    assert_eq!(
        status_line(&mut waiting, Duration::from_millis(300)).await,
        None,
        "served past the cap"
    );
    drop(holder);
    assert_eq!(
        status_line(&mut waiting, Duration::from_secs(5))
            .await
            .as_deref(),
        Some("HTTP/1.1 200 OK")
    );
}

#[tokio::test]
async fn shutdown_ends_within_the_grace_period_whatever_the_clients_do() {
    let server = start(quick()).await;
    // One client holds half a request, another an idle keep-alive connection.
    let mut half = TcpStream::connect(server.addr).await.unwrap();
    half.write_all(b"POST /v1/mati HTTP/1.1\r\nHost: x\r\ncontent-length: 50\r\n\r\n{")
        .await
        .unwrap();
    let _idle = TcpStream::connect(server.addr).await.unwrap();
    assert!(server.state.is_ready());
    server.stop.send(()).unwrap();
    let ended = timeout(Duration::from_secs(3), server.done).await;
    assert!(matches!(ended, Ok(Ok(Ok(())))), "{ended:?}");
    assert!(!server.state.is_ready(), "readiness reports draining");
}
