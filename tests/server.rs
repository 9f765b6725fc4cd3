//! The server loop against real sockets on port 0: slow and half-open clients, a declared
//! oversized body, the connection cap, and a shutdown that ends whatever the clients do.

mod support;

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

/// A GET of `/healthz` on a kept-alive connection.
const HEALTHZ: &[u8] = b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n";

/// A raw POST of the JSON `body` to `path` that asks the server to close after its answer.
fn post_request(path: &str, body: &str) -> String {
    format!(
        "POST {path} HTTP/1.1\r\nHost: x\r\ncontent-type: application/json\r\n\
         content-length: {}\r\nconnection: close\r\n\r\n{body}",
        body.len()
    )
}

/// The worked instance swept over `steps` points: a request that computes for a while.
fn long_sweep(steps: usize) -> String {
    let mut long: serde_json::Value =
        serde_json::from_str(include_str!("fixtures/worked-instance.json")).unwrap();
    long["sweep"] = serde_json::json!({"parameter": "/channel/r1/s1/H/r1", "complement": "r2",
        "from": 0.0, "to": 0.6, "steps": steps});
    long.to_string()
}

/// A new connection to `addr` that has sent `bytes`.
async fn sent(addr: std::net::SocketAddr, bytes: &[u8]) -> TcpStream {
    let mut stream = TcpStream::connect(addr).await.unwrap();
    stream.write_all(bytes).await.unwrap();
    stream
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

/// A body sent a byte at a time, each gap shorter than the body timeout, is cut when the whole
/// body has taken longer than it (before, only the gap between reads was bounded, and such a
/// client held its connection for ever).
#[tokio::test]
async fn a_body_dripped_a_byte_at_a_time_is_cut_off() {
    let server = start(quick()).await;
    let mut client = TcpStream::connect(server.addr).await.unwrap();
    client
        .write_all(b"POST /v1/mati HTTP/1.1\r\nHost: x\r\ncontent-type: application/json\r\ncontent-length: 100\r\n\r\n")
        .await
        .unwrap();
    let started = std::time::Instant::now();
    let dripping = tokio::spawn(async move {
        for _ in 0..40 {
            if client.write_all(b" ").await.is_err() {
                break;
            }
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
        client
    });
    let mut client = dripping.await.unwrap();
    let answer = read_to_close(&mut client, Duration::from_secs(5)).await;
    let answer = answer.expect("the connection is still open");
    assert!(answer.starts_with("HTTP/1.1 400"), "{answer}");
    assert!(answer.contains("not received within 200 ms"), "{answer}");
    assert!(started.elapsed() < Duration::from_secs(5));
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

/// Without tokens a client is its IP address: with `SDMC_MAX_SOLVES_PER_CLIENT` 1, a second
/// computation from the same address while the first runs gets a 503.
#[tokio::test]
async fn without_tokens_the_peer_address_names_the_client() {
    let server = start(Settings {
        max_solves_per_client: 1,
        queue_wait_ms: 0,
        ..Settings::default()
    })
    .await;
    let long = long_sweep(400);
    let mut first = sent(server.addr, post_request("/v1/sweep", &long).as_bytes()).await;
    support::until("the sweep taking a slot", || server.state.slots.busy() == 1).await;
    let quick = include_str!("fixtures/worked-instance.json");
    let mut second = sent(server.addr, post_request("/v1/codesign", quick).as_bytes()).await;
    let refused = status_line(&mut second, Duration::from_secs(5)).await;
    assert_eq!(refused.as_deref(), Some("HTTP/1.1 503 Service Unavailable"));
    let served = status_line(&mut first, Duration::from_secs(60)).await;
    assert_eq!(served.as_deref(), Some("HTTP/1.1 200 OK"));
    server.stop.send(()).unwrap();
}

/// The connection cap filled by clients that trickle their bodies: the one stalled longest is
/// closed to make room, so `/healthz` answers within about `STALLED_AFTER` (50 ms) rather than
/// when the body timeout (20 s here) frees a place. Before, it waited for the body timeout.
#[tokio::test]
async fn at_the_cap_a_trickler_makes_room_for_healthz() {
    let server = start(Settings {
        max_connections: 4,
        body_timeout_ms: 20_000,
        ..Settings::default()
    })
    .await;
    let mut tricklers = Vec::new();
    for _ in 0..4 {
        let head = b"POST /v1/mati HTTP/1.1\r\nHost: x\r\ncontent-type: application/json\r\n\
                     content-length: 100\r\n\r\n{";
        tricklers.push(sent(server.addr, head).await);
    }
    let mut probe = sent(server.addr, HEALTHZ).await;
    assert_eq!(
        status_line(&mut probe, Duration::from_secs(5))
            .await
            .as_deref(),
        Some("HTTP/1.1 200 OK")
    );
    // One trickler was closed to make room; the other three are still open.
    let mut closed = 0;
    for c in &mut tricklers {
        let got = read_to_close(c, Duration::from_millis(50)).await;
        assert_eq!(
            got.as_deref(),
            got.as_ref().map(|_| ""),
            "answered, not closed"
        );
        closed += usize::from(got.is_some());
    }
    assert_eq!(closed, 1);
}

/// A request being computed is never closed to make room, however long it is quiet: at the cap
/// of 1, with the one connection computing a long sweep, a newcomer waits in the backlog until
/// the sweep has answered and closed.
#[tokio::test]
async fn past_the_cap_a_request_in_computation_is_never_shed() {
    let server = start(Settings {
        max_connections: 1,
        ..Settings::default()
    })
    .await;
    let long = long_sweep(2000);
    let mut computing = sent(server.addr, post_request("/v1/sweep", &long).as_bytes()).await;
    let mut waiting = sent(server.addr, HEALTHZ).await;
    assert_eq!(
        status_line(&mut waiting, Duration::from_millis(500)).await,
        None,
        "served past the cap"
    );
    let answer = read_to_close(&mut computing, Duration::from_secs(60))
        .await
        .expect("the sweep answers");
    assert!(
        answer.starts_with("HTTP/1.1 200 OK"),
        "{}",
        &answer[..200.min(answer.len())]
    );
    assert_eq!(
        status_line(&mut waiting, Duration::from_secs(5))
            .await
            .as_deref(),
        Some("HTTP/1.1 200 OK")
    );
}

/// A client that pipelines requests for a 1.4 MB asset and reads none of the answers is cut
/// once its writes have been refused for the write timeout (300 ms here). Before, it held its
/// unsent answers for as long as it liked.
#[tokio::test]
async fn a_client_that_reads_nothing_is_cut_at_the_write_timeout() {
    let server = start(Settings {
        write_timeout_ms: 300,
        ..Settings::default()
    })
    .await;
    let mut greedy = TcpStream::connect(server.addr).await.unwrap();
    let one = "GET /docs/swagger-ui-bundle.js HTTP/1.1\r\nHost: x\r\n\r\n";
    greedy.write_all(one.repeat(20).as_bytes()).await.unwrap();
    tokio::time::sleep(Duration::from_millis(1500)).await;
    let got = read_to_close(&mut greedy, Duration::from_secs(5))
        .await
        .expect("the connection was closed");
    let answers = got.matches("HTTP/1.1 200 OK").count();
    assert!((1..20).contains(&answers), "{answers} answers");
}

/// With `SDMC_DRAIN_MS`, SIGTERM first turns `/readyz` to 503 while the service still accepts
/// and serves, so that a load balancer sees it go; then it stops and exits. Before, the listener
/// closed at once and no client ever saw the 503.
#[tokio::test]
async fn the_drain_shows_readyz_503_before_the_listener_closes() {
    let server = start(Settings {
        drain_ms: 1000,
        shutdown_grace_ms: 300,
        ..Settings::default()
    })
    .await;
    server.stop.send(()).unwrap();
    support::until("the drain starting", || !server.state.is_ready()).await;
    let mut probe = TcpStream::connect(server.addr).await.unwrap();
    probe
        .write_all(b"GET /readyz HTTP/1.1\r\nHost: x\r\nconnection: close\r\n\r\n")
        .await
        .unwrap();
    let answer = read_to_close(&mut probe, Duration::from_secs(2))
        .await
        .unwrap();
    assert!(
        answer.starts_with("HTTP/1.1 503 Service Unavailable"),
        "{answer}"
    );
    assert!(answer.contains("draining"), "{answer}");
    let ended = timeout(Duration::from_secs(3), server.done).await;
    assert!(matches!(ended, Ok(Ok(Ok(())))), "{ended:?}");
    assert!(
        TcpStream::connect(server.addr).await.is_err(),
        "still accepting"
    );
}

/// A request with both `Content-Length` and `Transfer-Encoding: chunked` is read by its chunks
/// (RFC 9112 section 6.3: the encoding wins), and the connection is closed after the answer, so
/// nothing smuggled behind it is read as a request of its own.
#[tokio::test]
async fn content_length_beside_chunked_is_read_by_chunks_and_closes() {
    let server = start(Settings::default()).await;
    let body = r#"{"L": 17.887, "zeta": 26.5415, "lambda_bar": 0.64}"#;
    let smuggled = "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n";
    let request = format!(
        "POST /v1/mati HTTP/1.1\r\nHost: x\r\ncontent-type: application/json\r\n\
         content-length: 4\r\ntransfer-encoding: chunked\r\n\r\n{:x}\r\n{body}\r\n0\r\n\r\n{smuggled}",
        body.len()
    );
    let mut client = TcpStream::connect(server.addr).await.unwrap();
    client.write_all(request.as_bytes()).await.unwrap();
    let answer = read_to_close(&mut client, Duration::from_secs(5))
        .await
        .expect("the connection was closed after the answer");
    assert!(answer.starts_with("HTTP/1.1 200 OK"), "{answer}");
    assert!(answer.contains("\"mati_s\":0.0098508"), "{answer}");
    assert_eq!(answer.matches("HTTP/1.1").count(), 1, "{answer}");
}
