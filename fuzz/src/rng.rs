//! A small seeded random number generator (xorshift64*, seeded through
//! splitmix64) and the "interesting" values the targets draw from.

/// xorshift64*: fast, deterministic, good enough to drive mutations.
#[derive(Debug, Clone)]
pub struct Rng(u64);

/// splitmix64 of `x`: spreads a seed over all 64 bits.
pub fn splitmix(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Rng {
    /// A generator seeded with `seed` (any value, 0 included).
    pub fn new(seed: u64) -> Rng {
        let s = splitmix(seed);
        Rng(if s == 0 { 0x1234_5678_9ABC_DEF1 } else { s })
    }

    /// The generator of input `index` of a target in a run seeded `seed`:
    /// every input can be regenerated alone (`fuzz --seed S --index I`).
    pub fn for_input(seed: u64, target: &str, index: u64) -> Rng {
        let t = target.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
            (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3)
        });
        Rng::new(splitmix(seed ^ t) ^ index.wrapping_mul(0x9E37_79B9_7F4A_7C15))
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// A number in `0..n` (0 when `n` is 0).
    pub fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next_u64() % n as u64) as usize
        }
    }

    /// A number in `lo..=hi`.
    pub fn range(&mut self, lo: usize, hi: usize) -> usize {
        lo + self.below(hi.saturating_sub(lo) + 1)
    }

    /// True with probability `p`.
    pub fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }

    /// A uniform number in `[0, 1)`.
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// One element of `items` (which must not be empty).
    pub fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }

    /// `n` random bytes.
    pub fn bytes(&mut self, n: usize) -> Vec<u8> {
        (0..n).map(|_| self.next_u64() as u8).collect()
    }

    /// A float that is often a corner case: NaN, ±∞, ±0, subnormal, huge,
    /// the edge of a thesis limit (±π/2), else a plain number of any scale.
    pub fn f64(&mut self) -> f64 {
        const SPECIAL: [f64; 16] = [
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            0.0,
            -0.0,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            f64::MIN,
            1e300,
            -1e300,
            std::f64::consts::FRAC_PI_2,
            -std::f64::consts::FRAC_PI_2,
            1.0,
            -1.0,
            1e8,
        ];
        match self.below(4) {
            0 => *self.pick(&SPECIAL),
            1 => f64::from_bits(self.next_u64()),
            2 => (self.unit() * 2.0 - 1.0) * 10f64.powi(self.range(0, 12) as i32 - 6),
            _ => (self.unit() * 2.0 - 1.0) * 4.0,
        }
    }

    /// A 32-bit value that is often a corner case for a CDR length field.
    pub fn u32(&mut self) -> u32 {
        const SPECIAL: [u32; 10] = [
            0,
            1,
            2,
            8,
            0xFFFF_FFFF,
            0xFFFF_FFFE,
            0x7FFF_FFFF,
            0x8000_0000,
            0x1000_0000,
            0x0010_0000,
        ];
        if self.chance(0.6) {
            *self.pick(&SPECIAL)
        } else {
            self.next_u64() as u32
        }
    }

    /// A string that is often hostile: empty, huge, NUL, control
    /// characters, invalid-looking escapes, unicode, numbers in odd forms.
    pub fn string(&mut self) -> String {
        const WORDS: [&str; 40] = [
            "",
            " ",
            "-",
            "--",
            "=",
            ":=",
            "nan",
            "NaN",
            "-nan",
            "inf",
            "-inf",
            "+inf",
            "infinity",
            "1e309",
            "-1e309",
            "1e-400",
            "0x10",
            "1_000",
            "١٢٣",
            "−1",
            "18446744073709551616",
            "-9223372036854775809",
            "4294967296",
            "\0",
            "\u{202e}",
            "🚁",
            "ẞ",
            "a\nb",
            "[",
            "]",
            "{",
            "}",
            "[1, 2",
            "{a: 1}",
            "~",
            "/",
            "//",
            "**",
            "__node",
            "\t",
        ];
        match self.below(5) {
            0 => self.pick(&WORDS).to_string(),
            1 => format!("{}", self.f64()),
            2 => format!("{}", self.next_u64() as i64 >> self.below(64)),
            3 => {
                let n = if self.chance(0.05) {
                    self.range(100, 5000)
                } else {
                    self.below(12)
                };
                (0..n)
                    .map(|_| match self.below(4) {
                        0 => char::from_u32(self.below(0x11_0000) as u32).unwrap_or('?'),
                        1 => char::from(self.below(0x20) as u8),
                        _ => char::from(b'a' + self.below(26) as u8),
                    })
                    .collect()
            }
            _ => format!("{}{}", self.pick(&WORDS), self.pick(&WORDS)),
        }
    }
}
