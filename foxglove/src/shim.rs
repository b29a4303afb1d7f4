//! The subprotocol front: accepts both WebSocket subprotocol offers.
//!
//! The Foxglove SDK's server (0.30) negotiates only `foxglove.sdk.v1` and
//! `foxglove.sdk.v1.1` and answers HTTP 400 to a client that offers only
//! `foxglove.websocket.v1`, the name of the same protocol that
//! `@foxglove/ws-protocol`'s `FoxgloveClient` and Lichtblick releases before
//! December 2025 offer; the SDK has no option for it. So the SDK listens on
//! an ephemeral port of 127.0.0.1, and this front listens where the user
//! connects (`address:port`, and a Unix socket with `unix_socket`). For each
//! connection it reads the HTTP upgrade request, and when the client offers
//! `foxglove.websocket.v1` but neither `foxglove.sdk.v1` nor
//! `foxglove.sdk.v1.1`, it asks the SDK for `foxglove.sdk.v1` instead and
//! names the client's own offer in the SDK's `101` answer. Every other
//! request, and every byte after the handshake, passes through unchanged.

use std::{net::SocketAddr, path::PathBuf, time::Duration};

use tokio::{
    io::{AsyncRead, AsyncReadExt, AsyncWrite, AsyncWriteExt},
    net::{TcpListener, TcpStream},
};

/// The subprotocol the SDK negotiates for a `foxglove.websocket.v1` client.
pub const SDK_V1: &str = "foxglove.sdk.v1";
/// The subprotocol's older name.
pub const WEBSOCKET_V1: &str = "foxglove.websocket.v1";
/// The SDK's newer subprotocol (schemas by reference).
pub const SDK_V1_1: &str = "foxglove.sdk.v1.1";

/// The largest HTTP head accepted (request or response).
pub const MAX_HEAD: usize = 16 * 1024;
/// How long a client may take to send its upgrade request.
pub const HEAD_TIMEOUT: Duration = Duration::from_secs(10);

/// What the front does with one upgrade request.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rewrite {
    /// The request to hand the SDK.
    pub request: Vec<u8>,
    /// Whether the SDK's answer must name `foxglove.websocket.v1` instead of
    /// `foxglove.sdk.v1`.
    pub rename_answer: bool,
}

fn is_protocol_header(line: &str) -> bool {
    line.split_once(':')
        .is_some_and(|(name, _)| name.trim().eq_ignore_ascii_case("sec-websocket-protocol"))
}

/// The subprotocols a request head offers, in order.
pub fn offered(head: &str) -> Vec<String> {
    head.split("\r\n")
        .skip(1)
        .filter(|l| is_protocol_header(l))
        .filter_map(|l| l.split_once(':').map(|(_, v)| v))
        .flat_map(|v| v.split(','))
        .map(|p| p.trim().to_string())
        .filter(|p| !p.is_empty())
        .collect()
}

/// The request head `head` (up to and including the blank line) as the SDK
/// gets it.
pub fn rewrite_request(head: &[u8]) -> Rewrite {
    let unchanged = Rewrite {
        request: head.to_vec(),
        rename_answer: false,
    };
    let Ok(text) = std::str::from_utf8(head) else {
        return unchanged;
    };
    let offers = offered(text);
    let sdk = offers.iter().any(|p| p == SDK_V1 || p == SDK_V1_1);
    if sdk || !offers.iter().any(|p| p == WEBSOCKET_V1) {
        return unchanged;
    }
    let mut out = String::with_capacity(text.len());
    let mut replaced = false;
    for line in text.split_inclusive("\r\n") {
        if is_protocol_header(line) {
            if !replaced {
                out.push_str("Sec-WebSocket-Protocol: ");
                out.push_str(SDK_V1);
                out.push_str("\r\n");
                replaced = true;
            }
        } else {
            out.push_str(line);
        }
    }
    Rewrite {
        request: out.into_bytes(),
        rename_answer: true,
    }
}

/// The SDK's answer head with `foxglove.sdk.v1` named `foxglove.websocket.v1`.
pub fn rename_answer(head: &[u8]) -> Vec<u8> {
    let Ok(text) = std::str::from_utf8(head) else {
        return head.to_vec();
    };
    let mut out = String::with_capacity(text.len() + 8);
    for line in text.split_inclusive("\r\n") {
        let is_sdk = is_protocol_header(line)
            && line
                .split_once(':')
                .is_some_and(|(_, v)| v.trim() == SDK_V1);
        if is_sdk {
            out.push_str("Sec-WebSocket-Protocol: ");
            out.push_str(WEBSOCKET_V1);
            out.push_str("\r\n");
        } else {
            out.push_str(line);
        }
    }
    out.into_bytes()
}

/// Read an HTTP head (up to the blank line) from `s`: the head, and what
/// came after it in the same reads.
pub async fn read_head<S: AsyncRead + Unpin>(s: &mut S) -> std::io::Result<(Vec<u8>, Vec<u8>)> {
    let mut buf = Vec::with_capacity(1024);
    let mut chunk = [0u8; 2048];
    loop {
        if let Some(end) = find_blank_line(&buf) {
            let rest = buf.split_off(end);
            return Ok((buf, rest));
        }
        if buf.len() > MAX_HEAD {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!("HTTP head longer than {MAX_HEAD} bytes"),
            ));
        }
        let n = s.read(&mut chunk).await?;
        if n == 0 {
            return Err(std::io::Error::new(
                std::io::ErrorKind::UnexpectedEof,
                "connection closed in the HTTP head",
            ));
        }
        buf.extend_from_slice(&chunk[..n]);
    }
}

/// The end (exclusive) of the first `\r\n\r\n`.
fn find_blank_line(b: &[u8]) -> Option<usize> {
    b.windows(4).position(|w| w == b"\r\n\r\n").map(|i| i + 4)
}

/// One client connection: handshake through the rewrite, then bytes both
/// ways until either side closes.
pub async fn relay<C: AsyncRead + AsyncWrite + Unpin>(
    mut client: C,
    backend: SocketAddr,
) -> std::io::Result<()> {
    let (head, rest) = tokio::time::timeout(HEAD_TIMEOUT, read_head(&mut client))
        .await
        .map_err(|_| {
            std::io::Error::new(std::io::ErrorKind::TimedOut, "no HTTP request in time")
        })??;
    let rw = rewrite_request(&head);
    let mut sdk = TcpStream::connect(backend).await?;
    sdk.set_nodelay(true)?;
    sdk.write_all(&rw.request).await?;
    sdk.write_all(&rest).await?;
    let (answer, after) = read_head(&mut sdk).await?;
    let answer = if rw.rename_answer {
        rename_answer(&answer)
    } else {
        answer
    };
    client.write_all(&answer).await?;
    client.write_all(&after).await?;
    tokio::io::copy_bidirectional(&mut client, &mut sdk).await?;
    Ok(())
}

/// Where the front listens.
#[derive(Debug, Clone)]
pub enum Front {
    Tcp(SocketAddr),
    Unix(PathBuf),
}

/// A bound front.
pub enum Bound {
    Tcp(TcpListener),
    Unix(tokio::net::UnixListener, PathBuf),
}

impl Bound {
    /// Bind `front` (a stale Unix socket file is replaced).
    pub async fn bind(front: &Front) -> std::io::Result<Bound> {
        match front {
            Front::Tcp(a) => Ok(Bound::Tcp(TcpListener::bind(a).await?)),
            Front::Unix(p) => {
                if p.exists() {
                    std::fs::remove_file(p)?;
                }
                Ok(Bound::Unix(tokio::net::UnixListener::bind(p)?, p.clone()))
            }
        }
    }

    /// What it is bound to, for the log.
    pub fn describe(&self) -> String {
        match self {
            Bound::Tcp(l) => match l.local_addr() {
                Ok(a) => format!("ws://{a}"),
                Err(_) => "ws://?".into(),
            },
            Bound::Unix(_, p) => format!("unix:{}", p.display()),
        }
    }

    /// The TCP port, if TCP.
    pub fn port(&self) -> Option<u16> {
        match self {
            Bound::Tcp(l) => l.local_addr().ok().map(|a| a.port()),
            Bound::Unix(..) => None,
        }
    }

    /// Accept connections for ever, each relayed to `backend`.
    pub async fn serve(self, backend: SocketAddr) {
        loop {
            match &self {
                Bound::Tcp(l) => match l.accept().await {
                    Ok((s, _)) => {
                        let _ = s.set_nodelay(true);
                        tokio::spawn(finish(relay(s, backend)));
                    }
                    Err(e) => accept_failed(e).await,
                },
                Bound::Unix(l, _) => match l.accept().await {
                    Ok((s, _)) => {
                        tokio::spawn(finish(relay(s, backend)));
                    }
                    Err(e) => accept_failed(e).await,
                },
            }
        }
    }
}

impl Drop for Bound {
    fn drop(&mut self) {
        if let Bound::Unix(_, p) = self {
            let _ = std::fs::remove_file(p);
        }
    }
}

async fn finish(f: impl std::future::Future<Output = std::io::Result<()>>) {
    if let Err(e) = f.await {
        log::debug!("connection: {e}");
    }
}

async fn accept_failed(e: std::io::Error) {
    // e.g. too many open files: wait instead of spinning
    log::warn!("accept: {e}");
    tokio::time::sleep(Duration::from_millis(100)).await;
}

#[cfg(test)]
mod tests {
    use super::*;

    const REQ: &str = "GET / HTTP/1.1\r\nHost: localhost:8765\r\nUpgrade: websocket\r\n\
        Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n\
        Sec-WebSocket-Version: 13\r\nsec-websocket-protocol: foxglove.websocket.v1\r\n\r\n";

    #[test]
    fn the_old_name_alone_is_asked_for_as_sdk_v1_and_answered_by_its_name() {
        let rw = rewrite_request(REQ.as_bytes());
        assert!(rw.rename_answer);
        let text = String::from_utf8(rw.request).unwrap();
        assert_eq!(offered(&text), vec![SDK_V1.to_string()]);
        // every other line as it was, the blank line kept
        assert!(text.starts_with("GET / HTTP/1.1\r\nHost: localhost:8765\r\n"));
        assert!(text.contains("Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"));
        assert!(text.ends_with("\r\n\r\n"));
        let answer = b"HTTP/1.1 101 Switching Protocols\r\nupgrade: websocket\r\n\
            sec-websocket-protocol: foxglove.sdk.v1\r\n\r\n";
        let renamed = String::from_utf8(rename_answer(answer)).unwrap();
        assert!(renamed.contains("Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n"));
        assert!(!renamed.contains(SDK_V1));
        assert!(renamed.starts_with("HTTP/1.1 101 Switching Protocols\r\n"));
        assert!(renamed.ends_with("\r\n\r\n"));
    }

    #[test]
    fn an_sdk_offer_passes_unchanged() {
        for offer in [
            "foxglove.sdk.v1",
            "foxglove.sdk.v1, foxglove.websocket.v1",
            "foxglove.websocket.v1, foxglove.sdk.v1.1",
        ] {
            let req = REQ.replace("foxglove.websocket.v1", offer);
            let rw = rewrite_request(req.as_bytes());
            assert_eq!(rw.request, req.as_bytes(), "{offer}");
            assert!(!rw.rename_answer);
        }
    }

    #[test]
    fn offers_split_over_several_headers_are_read() {
        let req = REQ.replace(
            "sec-websocket-protocol: foxglove.websocket.v1\r\n",
            "Sec-WebSocket-Protocol: other\r\nSec-WebSocket-Protocol: x, foxglove.websocket.v1\r\n",
        );
        assert_eq!(offered(&req), vec!["other", "x", "foxglove.websocket.v1"]);
        let rw = rewrite_request(req.as_bytes());
        let text = String::from_utf8(rw.request).unwrap();
        assert_eq!(offered(&text), vec![SDK_V1.to_string()]);
    }

    #[test]
    fn no_foxglove_offer_passes_unchanged_for_the_sdk_to_refuse() {
        let req = REQ.replace("foxglove.websocket.v1", "chat");
        let rw = rewrite_request(req.as_bytes());
        assert_eq!(rw.request, req.as_bytes());
        assert!(!rw.rename_answer);
        let none = REQ.replace("sec-websocket-protocol: foxglove.websocket.v1\r\n", "");
        assert!(!rewrite_request(none.as_bytes()).rename_answer);
        // not UTF-8: passed on as it is
        let bad = [0xff, 0xfe, b'\r', b'\n', b'\r', b'\n'];
        assert_eq!(rewrite_request(&bad).request, bad.to_vec());
    }

    #[test]
    fn a_head_is_found_with_what_follows_it() {
        let rt = tokio::runtime::Builder::new_current_thread()
            .build()
            .unwrap();
        let (head, rest) = rt
            .block_on(read_head(
                &mut &b"GET / HTTP/1.1\r\nA: b\r\n\r\n\x81\x01x"[..],
            ))
            .unwrap();
        assert_eq!(head, b"GET / HTTP/1.1\r\nA: b\r\n\r\n");
        assert_eq!(rest, b"\x81\x01x");
        let short = rt.block_on(read_head(&mut &b"GET / HTTP/1.1\r\n"[..]));
        assert!(short.is_err());
        let long = vec![b'a'; MAX_HEAD + 4096];
        assert!(rt.block_on(read_head(&mut &long[..])).is_err());
    }
}
