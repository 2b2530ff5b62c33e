//! Bearer-token authentication: with a token configured (`--token-env VAR`
//! or `[server] token_env`), every route but `/healthz` needs
//! `Authorization: Bearer <token>`; anything else is a 401 in the error
//! shape. `/healthz` stays open so that probes and load balancers need no
//! secret. A client that can only be given a URL (OpenRLHF's
//! `--reward.remote_url`) puts the token in it as the password,
//! `http://pigeon:<token>@host:port/get_reward`, which HTTP clients send as
//! `Authorization: Basic`; that password is accepted as the token too.
//!
//! The comparison is of SHA-256 digests, byte by byte without an early exit,
//! so its time says nothing about how much of a guess was right, nor about
//! the token's length.

use std::sync::Arc;

use axum::extract::{Request, State};
use axum::http::{HeaderValue, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use sha2::{Digest, Sha256};

use super::error::{ApiError, ErrorCode};

/// A configured token, kept only as its digest.
#[derive(Clone)]
pub struct Token {
    digest: [u8; 32],
}

impl std::fmt::Debug for Token {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Token(..)")
    }
}

impl Token {
    /// The token `secret`.
    pub fn new(secret: &str) -> Self {
        Token {
            digest: Sha256::digest(secret.as_bytes()).into(),
        }
    }

    /// Whether `offered` is the token, in time independent of where they differ.
    pub fn matches(&self, offered: &[u8]) -> bool {
        let offered: [u8; 32] = Sha256::digest(offered).into();
        let difference = self
            .digest
            .iter()
            .zip(offered.iter())
            .fold(0u8, |acc, (a, b)| acc | (a ^ b));
        std::hint::black_box(difference) == 0
    }
}

/// The route that needs no token.
const OPEN_ROUTE: &str = "/healthz";

/// The middleware: pass a request with the right token (or to `/healthz`),
/// answer anything else 401.
pub async fn require_token(State(token): State<Arc<Token>>, request: Request, next: Next) -> Response {
    if request.uri().path() == OPEN_ROUTE {
        return next.run(request).await;
    }
    let offered = request
        .headers()
        .get(header::AUTHORIZATION)
        .map(HeaderValue::as_bytes)
        .and_then(credentials);
    match offered {
        Some(offered) if token.matches(&offered) => next.run(request).await,
        Some(_) => unauthorized("wrong bearer token"),
        None => {
            unauthorized("missing `Authorization: Bearer <token>`; the server was started with a token (--token-env)")
        }
    }
}

/// The token an `Authorization` value offers: a `Bearer` token, or the
/// password of `Basic` credentials (scheme names are case-insensitive, RFC
/// 9110 §11.1).
fn credentials(value: &[u8]) -> Option<Vec<u8>> {
    let (scheme, rest) = value.split_at(value.iter().position(|&c| c == b' ')?);
    let rest = rest.trim_ascii();
    if rest.is_empty() {
        return None;
    }
    if scheme.eq_ignore_ascii_case(b"bearer") {
        return Some(rest.to_vec());
    }
    if scheme.eq_ignore_ascii_case(b"basic") {
        use base64::Engine;
        let decoded = base64::engine::general_purpose::STANDARD.decode(rest).ok()?;
        let colon = decoded.iter().position(|&c| c == b':')?;
        let password = &decoded[colon + 1..];
        return (!password.is_empty()).then(|| password.to_vec());
    }
    None
}

fn unauthorized(message: &str) -> Response {
    let mut response = ApiError::new(StatusCode::UNAUTHORIZED, ErrorCode::Unauthorized, message).into_response();
    response
        .headers_mut()
        .insert(header::WWW_AUTHENTICATE, HeaderValue::from_static("Bearer"));
    response
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_token_matches_itself_only() {
        let token = Token::new("s3cret");
        assert!(token.matches(b"s3cret"));
        for wrong in [&b""[..], b"s3cre", b"s3cret ", b"S3cret", b"s3cret\0"] {
            assert!(!token.matches(wrong), "{wrong:?}");
        }
    }

    #[test]
    fn credentials_are_a_bearer_token_or_a_basic_password() {
        assert_eq!(credentials(b"Bearer abc").as_deref(), Some(&b"abc"[..]));
        assert_eq!(credentials(b"bearer  abc ").as_deref(), Some(&b"abc"[..]));
        assert_eq!(credentials(b"BEARER abc").as_deref(), Some(&b"abc"[..]));
        // base64("pigeon:s3cret") and base64(":s3cret")
        assert_eq!(
            credentials(b"Basic cGlnZW9uOnMzY3JldA==").as_deref(),
            Some(&b"s3cret"[..])
        );
        assert_eq!(credentials(b"basic OnMzY3JldA==").as_deref(), Some(&b"s3cret"[..]));
        for bad in [
            &b"Basic abc"[..],
            b"Basic cGlnZW9u",     // "pigeon": no password
            b"Basic cGlnZW9uOg==", // "pigeon:": an empty one
            b"Bearer",
            b"Bearer ",
            b"Bearerabc",
            b"Digest abc",
            b"",
        ] {
            assert_eq!(credentials(bad), None, "{bad:?}");
        }
    }
}
