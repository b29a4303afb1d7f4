//! Serialized form of messages: encapsulation header + CDR body.

use byteorder::{BigEndian, LittleEndian};
use serde::{de::DeserializeOwned, Serialize};

/// Encapsulation header of little-endian plain CDR (`CDR_LE`), as written by
/// ROS 2 and RustDDS and stored in MCAP files: representation id `0x0001`,
/// options `0x0000`.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Why a message could not be encoded or decoded.
#[derive(Debug, thiserror::Error)]
pub enum CdrError {
    /// Fewer than the 4 bytes of the encapsulation header.
    #[error("serialized message too short: {0} bytes, the encapsulation header alone is 4")]
    TooShort(usize),
    /// A representation other than plain CDR (e.g. XCDR2 or PL_CDR).
    #[error("unsupported encapsulation {0:02x?}: only plain CDR (00 00 big-endian, 00 01 little-endian) is supported")]
    UnsupportedEncapsulation([u8; 2]),
    /// The CDR encoder failed.
    #[error("CDR encoding failed: {0}")]
    Encode(#[source] cdr_encoding::Error),
    /// The body does not hold a valid message of the expected type.
    #[error("CDR decoding failed: {0}")]
    Decode(#[source] cdr_encoding::Error),
}

/// Serialize `msg` as it goes on the wire and into MCAP files:
/// [`CDR_LE_HEADER`] followed by the little-endian CDR body.
///
/// The encoder is `cdr-encoding`, the one RustDDS (and so ros2-client) uses.
pub fn to_cdr_bytes<M: Serialize>(msg: &M) -> Result<Vec<u8>, CdrError> {
    let body = cdr_encoding::to_vec::<M, LittleEndian>(msg).map_err(CdrError::Encode)?;
    let mut out = Vec::with_capacity(4 + body.len());
    out.extend_from_slice(&CDR_LE_HEADER);
    out.extend_from_slice(&body);
    Ok(out)
}

/// Deserialize a message from encapsulation header + CDR body, in either
/// byte order. Trailing padding after the body is ignored.
pub fn from_cdr_bytes<M: DeserializeOwned>(bytes: &[u8]) -> Result<M, CdrError> {
    if bytes.len() < 4 {
        return Err(CdrError::TooShort(bytes.len()));
    }
    let body = &bytes[4..];
    let (msg, _consumed) = match [bytes[0], bytes[1]] {
        [0x00, 0x01] => cdr_encoding::from_bytes::<M, LittleEndian>(body),
        [0x00, 0x00] => cdr_encoding::from_bytes::<M, BigEndian>(body),
        other => return Err(CdrError::UnsupportedEncapsulation(other)),
    }
    .map_err(CdrError::Decode)?;
    Ok(msg)
}
