//! The one place control messages are encoded: a versioned envelope
//! (`IBRI`, a little-endian u16 version, then the bincode body), so the
//! encoding can be swapped without touching either side.

use serde::de::DeserializeOwned;
use serde::Serialize;
use thiserror::Error;

use crate::control::{Request, Response};

/// Version of the control envelope; bumped on any message change.
pub const CONTROL_VERSION: u16 = 3;
const MAGIC: &[u8; 4] = b"IBRI";
const HEADER: usize = 6;
/// Largest control message (bytes): bounds decoding of hostile input.
pub const MAX_MESSAGE: usize = 1 << 20;

#[derive(Debug, Error, Clone, PartialEq, Eq)]
pub enum CodecError {
    #[error("message too short ({0} bytes)")]
    Truncated(usize),
    #[error("not an IBRI control message")]
    BadMagic,
    #[error("control message version {got}, this build speaks {CONTROL_VERSION}")]
    UnsupportedVersion { got: u16 },
    #[error("message of {0} bytes exceeds the limit")]
    TooLarge(usize),
    #[error("undecodable message: {0}")]
    Malformed(String),
}

fn config() -> impl bincode::config::Config {
    bincode::config::standard().with_limit::<MAX_MESSAGE>()
}

fn encode<T: Serialize>(value: &T) -> Vec<u8> {
    let mut out = Vec::with_capacity(64);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&CONTROL_VERSION.to_le_bytes());
    let body =
        bincode::serde::encode_to_vec(value, config()).expect("control messages always encode");
    out.extend_from_slice(&body);
    out
}

fn decode<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, CodecError> {
    if bytes.len() > MAX_MESSAGE {
        return Err(CodecError::TooLarge(bytes.len()));
    }
    if bytes.len() < HEADER {
        return Err(CodecError::Truncated(bytes.len()));
    }
    if &bytes[..4] != MAGIC {
        return Err(CodecError::BadMagic);
    }
    let got = u16::from_le_bytes([bytes[4], bytes[5]]);
    if got != CONTROL_VERSION {
        return Err(CodecError::UnsupportedVersion { got });
    }
    let (value, used) = bincode::serde::decode_from_slice(&bytes[HEADER..], config())
        .map_err(|e| CodecError::Malformed(e.to_string()))?;
    if used != bytes.len() - HEADER {
        return Err(CodecError::Malformed(format!(
            "{} trailing bytes",
            bytes.len() - HEADER - used
        )));
    }
    Ok(value)
}

pub fn encode_request(r: &Request) -> Vec<u8> {
    encode(r)
}

pub fn decode_request(bytes: &[u8]) -> Result<Request, CodecError> {
    decode(bytes)
}

pub fn encode_response(r: &Response) -> Vec<u8> {
    encode(r)
}

pub fn decode_response(bytes: &[u8]) -> Result<Response, CodecError> {
    decode(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::{ControlError, StartRequest};
    use crate::{Rect, TargetId};

    #[test]
    fn round_trips_and_rejects_bad_envelopes() {
        let r = Request::Start(StartRequest {
            camera: "cam".into(),
            rect: Rect {
                x: 1.5,
                y: 2.0,
                width: 10.0,
                height: 20.0,
            },
            normalized: false,
            preset: Some("ibri".into()),
            name: None,
            lease_ms: Some(500),
            overrides: vec![("learning_rate".into(), "0.02".into())],
            wait_ms: Some(2000),
        });
        let bytes = encode_request(&r);
        assert_eq!(decode_request(&bytes), Ok(r));
        let e = Response::Error(ControlError::UnknownTarget {
            target: TargetId(7),
        });
        assert_eq!(decode_response(&encode_response(&e)), Ok(e));
        assert_eq!(decode_request(b"IBR"), Err(CodecError::Truncated(3)));
        assert_eq!(decode_request(b"XXXX\x01\x00"), Err(CodecError::BadMagic));
        let mut other = bytes.clone();
        other[4] = 9;
        assert_eq!(
            decode_request(&other),
            Err(CodecError::UnsupportedVersion { got: 9 })
        );
        assert!(matches!(
            decode_request(&bytes[..bytes.len() - 1]),
            Err(CodecError::Malformed(_))
        ));
        let mut extra = bytes.clone();
        extra.push(0);
        assert!(matches!(
            decode_request(&extra),
            Err(CodecError::Malformed(_))
        ));
        // A hostile length prefix must not allocate gigabytes.
        let mut huge = b"IBRI\x02\x00\x00".to_vec();
        huge.extend_from_slice(&[0xfc, 0xff, 0xff, 0xff, 0x7f]);
        assert!(decode_request(&huge).is_err());
    }
}
