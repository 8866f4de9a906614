//! The WebSocket upgrade's rules: which subprotocol, whose token, which listen address.
//!
//! Owns subprotocol negotiation (the server accepts both names of the one wire format:
//! `foxglove.websocket.v1`, offered by Lichtblick and older Foxglove clients and spoken by
//! foxglove_bridge, and `foxglove.sdk.v1`, offered and required by the Foxglove SDK; never
//! `foxglove.sdk.v1.1`, whose schema table sitescan does not implement), the token check of the
//! upgrade request (`Authorization: Bearer T` or a `token` query parameter), and the rule that
//! a server listening beyond loopback must have a token. The HTTP itself is the app's.

use std::net::SocketAddr;

pub const SUBPROTOCOL_SDK_V1: &str = "foxglove.sdk.v1";
pub const SUBPROTOCOL_WEBSOCKET_V1: &str = "foxglove.websocket.v1";

/// The subprotocols sitescan speaks, in the order its client offers them.
pub const SUBPROTOCOLS: [&str; 2] = [SUBPROTOCOL_SDK_V1, SUBPROTOCOL_WEBSOCKET_V1];

/// Why an upgrade or a listen address is refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum AuthError {
    #[error("refusing to listen on {addr} without a token: a non-loopback address needs --token")]
    NonLoopbackWithoutToken { addr: SocketAddr },
    #[error("the token is empty")]
    EmptyToken,
    #[error("no token: send `Authorization: Bearer <token>` or `?token=<token>`")]
    MissingToken,
    #[error("wrong token")]
    WrongToken,
}

/// The subprotocol to answer, given every `Sec-WebSocket-Protocol` header value of the request
/// (each may list several, comma separated): the first offered that sitescan speaks.
pub fn choose_subprotocol<'a>(offered: impl IntoIterator<Item = &'a str>) -> Option<&'static str> {
    offered
        .into_iter()
        .flat_map(|v| v.split(','))
        .map(str::trim)
        .find_map(|p| SUBPROTOCOLS.into_iter().find(|s| *s == p))
}

/// A listen address is allowed on loopback, or anywhere with a non-empty token.
pub fn check_listen(addr: SocketAddr, token: Option<&str>) -> Result<(), AuthError> {
    match token {
        Some("") => Err(AuthError::EmptyToken),
        Some(_) => Ok(()),
        None if addr.ip().is_loopback() => Ok(()),
        None => Err(AuthError::NonLoopbackWithoutToken { addr }),
    }
}

/// Checks the upgrade request's token against the server's (`expected`; `None` = no token
/// needed). `authorization` is the `Authorization` header, `query` the request URI's query.
pub fn check_token(
    expected: Option<&str>,
    authorization: Option<&str>,
    query: Option<&str>,
) -> Result<(), AuthError> {
    let Some(expected) = expected else {
        return Ok(());
    };
    let from_header = authorization.and_then(|h| {
        let (scheme, rest) = h.trim().split_once(' ')?;
        scheme
            .eq_ignore_ascii_case("bearer")
            .then(|| rest.trim().to_string())
    });
    let from_query = query.and_then(|q| {
        q.split('&')
            .filter_map(|kv| kv.split_once('='))
            .find(|(k, _)| *k == "token")
            .map(|(_, v)| percent_decode(v))
    });
    let given = from_header.or(from_query).ok_or(AuthError::MissingToken)?;
    if constant_time_eq(given.as_bytes(), expected.as_bytes()) {
        Ok(())
    } else {
        Err(AuthError::WrongToken)
    }
}

/// Compares without an early exit, so that timing does not tell how much of a guess was right.
fn constant_time_eq(a: &[u8], b: &[u8]) -> bool {
    if a.len() != b.len() {
        return false;
    }
    a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

/// `%XX` and `+` decoding of a query value; bad escapes are kept as written.
fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'%' if i + 2 < b.len() => {
                match std::str::from_utf8(&b[i + 1..i + 3])
                    .ok()
                    .and_then(|h| u8::from_str_radix(h, 16).ok())
                {
                    Some(v) => {
                        out.push(v);
                        i += 3;
                    }
                    None => {
                        out.push(b'%');
                        i += 1;
                    }
                }
            }
            b'+' => {
                out.push(b' ');
                i += 1;
            }
            c => {
                out.push(c);
                i += 1;
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_subprotocol_names_are_accepted_and_v1_1_is_not() {
        assert_eq!(
            choose_subprotocol(["foxglove.websocket.v1"]),
            Some(SUBPROTOCOL_WEBSOCKET_V1)
        );
        assert_eq!(
            choose_subprotocol(["foxglove.sdk.v1.1, foxglove.sdk.v1"]),
            Some(SUBPROTOCOL_SDK_V1)
        );
        assert_eq!(
            choose_subprotocol(["chat", "foxglove.websocket.v1"]),
            Some(SUBPROTOCOL_WEBSOCKET_V1)
        );
        assert_eq!(choose_subprotocol(["foxglove.sdk.v1.1"]), None);
        assert_eq!(choose_subprotocol([]), None);
    }

    #[test]
    fn non_loopback_listen_needs_a_token() {
        let lo: SocketAddr = "127.0.0.1:8765".parse().unwrap();
        let lo6: SocketAddr = "[::1]:8765".parse().unwrap();
        let any: SocketAddr = "0.0.0.0:8765".parse().unwrap();
        assert_eq!(check_listen(lo, None), Ok(()));
        assert_eq!(check_listen(lo6, None), Ok(()));
        assert_eq!(
            check_listen(any, None),
            Err(AuthError::NonLoopbackWithoutToken { addr: any })
        );
        assert_eq!(check_listen(any, Some("s3cret")), Ok(()));
        assert_eq!(check_listen(lo, Some("")), Err(AuthError::EmptyToken));
    }

    #[test]
    fn token_from_bearer_header_or_query_parameter() {
        assert_eq!(check_token(None, None, None), Ok(()));
        let t = Some("a b+c");
        assert_eq!(check_token(t, Some("Bearer a b+c"), None), Ok(()));
        assert_eq!(check_token(t, Some("bearer  a b+c "), None), Ok(()));
        assert_eq!(check_token(t, None, Some("x=1&token=a%20b%2Bc")), Ok(()));
        assert_eq!(check_token(t, None, None), Err(AuthError::MissingToken));
        assert_eq!(
            check_token(t, Some("Basic abc"), Some("tok=1")),
            Err(AuthError::MissingToken)
        );
        assert_eq!(
            check_token(t, Some("Bearer wrong"), None),
            Err(AuthError::WrongToken)
        );
        assert_eq!(
            check_token(t, None, Some("token=a%2")),
            Err(AuthError::WrongToken)
        );
    }
}
