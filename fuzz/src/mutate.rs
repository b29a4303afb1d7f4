//! Byte-level mutations that know the CDR layout: the 4-byte encapsulation
//! header, 4-aligned length fields (sequences, strings) and 8-aligned
//! doubles, besides the usual bit flips, truncation and junk.

use crate::rng::Rng;

/// Representation ids worth trying: CDR BE/LE, PL_CDR BE/LE, XCDR2, junk.
const HEADERS: [[u8; 2]; 8] = [
    [0, 0],
    [0, 1],
    [0, 2],
    [0, 3],
    [0, 6],
    [0, 7],
    [0, 10],
    [0xff, 0xff],
];

/// Apply 1–4 random mutations to a serialized message (header + CDR body).
/// `other` is another valid encoding, for splicing.
pub fn mutate_cdr(rng: &mut Rng, bytes: &mut Vec<u8>, other: &[u8]) {
    for _ in 0..rng.range(1, 4) {
        let body = bytes.len().saturating_sub(4);
        match rng.below(11) {
            // bit flip
            0 if !bytes.is_empty() => {
                let i = rng.below(bytes.len());
                bytes[i] ^= 1 << rng.below(8);
            }
            // random byte
            1 if !bytes.is_empty() => {
                let i = rng.below(bytes.len());
                bytes[i] = rng.next_u64() as u8;
            }
            // truncate
            2 => {
                let n = rng.below(bytes.len() + 1);
                bytes.truncate(n);
            }
            // append junk
            3 => {
                let n = rng.range(1, 64);
                bytes.extend(rng.bytes(n));
            }
            // a 4-aligned u32 (a length field, a count) set to a corner case,
            // in the byte order the header announces
            4 | 5 if body >= 4 => {
                let i = 4 + 4 * rng.below(body / 4);
                let v = rng.u32();
                let b = if bytes[1] & 1 == 1 {
                    v.to_le_bytes()
                } else {
                    v.to_be_bytes()
                };
                bytes[i..i + 4].copy_from_slice(&b);
            }
            // an 8-aligned double set to NaN, ∞, huge, ...
            6 | 7 if body >= 8 => {
                let i = 4 + 8 * rng.below(body / 8);
                let v = rng.f64();
                let b = if bytes[1] & 1 == 1 {
                    v.to_le_bytes()
                } else {
                    v.to_be_bytes()
                };
                bytes[i..i + 8].copy_from_slice(&b);
            }
            // another encapsulation header
            8 if bytes.len() >= 2 => {
                let h = rng.pick(&HEADERS);
                bytes[..2].copy_from_slice(h);
            }
            // insert or delete a run
            9 => {
                let at = rng.below(bytes.len() + 1);
                if rng.chance(0.5) {
                    let n = rng.range(1, 16);
                    let run = rng.bytes(n);
                    bytes.splice(at..at, run);
                } else {
                    let end = (at + rng.range(1, 16)).min(bytes.len());
                    bytes.drain(at..end);
                }
            }
            // splice with another encoding
            _ => {
                let cut = rng.below(bytes.len() + 1);
                let from = rng.below(other.len() + 1);
                bytes.truncate(cut);
                bytes.extend_from_slice(&other[from..]);
            }
        }
    }
}

/// Mutate a text (YAML, JSON): replace, insert or delete characters or whole
/// tokens.
pub fn mutate_text(rng: &mut Rng, text: &str) -> String {
    let mut chars: Vec<char> = text.chars().collect();
    for _ in 0..rng.range(1, 4) {
        let at = rng.below(chars.len() + 1);
        match rng.below(4) {
            0 if at < chars.len() => {
                chars.remove(at);
            }
            1 => {
                const PUNCT: [char; 14] = [
                    ':', '-', '[', ']', '{', '}', ',', '\n', ' ', '"', '\'', '&', '*', '!',
                ];
                chars.insert(at, *rng.pick(&PUNCT));
            }
            2 => {
                let s = rng.string();
                for (k, c) in s.chars().enumerate() {
                    chars.insert(at + k, c);
                }
            }
            _ => {
                let end = (at + rng.range(1, 8)).min(chars.len());
                chars.drain(at..end);
            }
        }
    }
    chars.into_iter().collect()
}

/// Hex of `bytes`, for reproducing an input.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}
