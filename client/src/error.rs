//! Errors of the client library.

use ibri_proto::codec::CodecError;
use ibri_proto::names::NameError;
use ibri_proto::services::ServiceError;
use ibri_proto::ControlError;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum ClientError {
    #[error(transparent)]
    Name(#[from] NameError),
    #[error(transparent)]
    Service(#[from] ServiceError),
    #[error("transport: {0}")]
    Transport(String),
    /// No daemon answered: it is not running, or is restarting.
    #[error(
        "no answer from the daemon of instance '{instance}' to {request} within {waited_ms} ms"
    )]
    Timeout {
        instance: String,
        request: &'static str,
        waited_ms: u64,
    },
    /// The daemon refused the request.
    #[error("daemon refused: {0}")]
    Rejected(ControlError),
    #[error("reply undecodable: {0}")]
    Codec(CodecError),
    #[error("unexpected reply to {request}: {reply}")]
    Unexpected {
        request: &'static str,
        reply: String,
    },
    #[error("frame: {0}")]
    Frame(String),
}

// By hand, not `#[from]`, which would also make the cause the error's
// `source`: it is in the message already, and a chain would print it twice.
impl From<ControlError> for ClientError {
    fn from(e: ControlError) -> Self {
        ClientError::Rejected(e)
    }
}

impl From<CodecError> for ClientError {
    fn from(e: CodecError) -> Self {
        ClientError::Codec(e)
    }
}
