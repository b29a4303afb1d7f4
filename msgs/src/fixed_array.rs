//! Serde for fixed-size arrays `T[N]` of any length, as a CDR fixed array:
//! N elements, no length prefix (what serde's built-in arrays do, but they
//! stop at N = 32). Used by the generated code via `#[serde(with)]`.

use std::{fmt, marker::PhantomData};

use serde::{
    de::{Error as _, SeqAccess, Visitor},
    ser::SerializeTuple,
    Deserialize, Deserializer, Serialize, Serializer,
};

/// Serialize `[T; N]` as a tuple of N elements.
pub fn serialize<S, T, const N: usize>(a: &[T; N], s: S) -> Result<S::Ok, S::Error>
where
    S: Serializer,
    T: Serialize,
{
    let mut t = s.serialize_tuple(N)?;
    for e in a {
        t.serialize_element(e)?;
    }
    t.end()
}

/// Deserialize `[T; N]` from a tuple of N elements.
pub fn deserialize<'de, D, T, const N: usize>(d: D) -> Result<[T; N], D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    struct V<T, const N: usize>(PhantomData<T>);
    impl<'de, T: Deserialize<'de>, const N: usize> Visitor<'de> for V<T, N> {
        type Value = [T; N];
        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            write!(f, "an array of {N} elements")
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<[T; N], A::Error> {
            let mut v = Vec::with_capacity(N);
            for i in 0..N {
                match seq.next_element()? {
                    Some(e) => v.push(e),
                    None => return Err(A::Error::invalid_length(i, &self)),
                }
            }
            v.try_into()
                .map_err(|_| A::Error::custom("fixed array length mismatch"))
        }
    }
    d.deserialize_tuple(N, V::<T, N>(PhantomData))
}
