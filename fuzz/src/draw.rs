//! Where the arguments of a fuzzed call come from: its own bytes first (the fuzzer's input,
//! or random bytes in the seeded suite), then a generator seeded by those bytes, so that a
//! short input still gives a complete call.

/// xorshift64*: seeded, reproducible.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    pub fn word(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    pub fn below(&mut self, n: usize) -> usize {
        (self.word() % n as u64) as usize
    }
    pub fn pick<T: Copy>(&mut self, xs: &[T]) -> T {
        xs[self.below(xs.len())]
    }
}

/// Choices drawn from bytes, then from an [`Rng`] seeded by them.
pub struct Draw<'a> {
    bytes: &'a [u8],
    pos: usize,
    rng: Rng,
}

impl<'a> Draw<'a> {
    pub fn new(bytes: &'a [u8]) -> Draw<'a> {
        Draw { bytes, pos: 0, rng: Rng::new(fmi_export::model_description::fnv1a(bytes, 0)) }
    }

    fn byte(&mut self) -> Option<u8> {
        let b = self.bytes.get(self.pos).copied();
        self.pos += b.is_some() as usize;
        b
    }

    /// A 64-bit word: eight bytes (little-endian) while they last.
    pub fn word(&mut self) -> u64 {
        match self.bytes.get(self.pos..self.pos + 8) {
            Some(b) => {
                self.pos += 8;
                u64::from_le_bytes(b.try_into().unwrap())
            }
            None => {
                self.pos = self.bytes.len();
                self.rng.word()
            }
        }
    }

    /// An index below `n` (> 0): one byte for n ≤ 256, two above.
    pub fn below(&mut self, n: usize) -> usize {
        let x = match (self.byte(), n > 256) {
            (Some(lo), false) => lo as usize,
            (Some(lo), true) => lo as usize | (self.byte().unwrap_or(0) as usize) << 8,
            (None, _) => return self.rng.below(n),
        };
        x % n
    }

    pub fn pick<T: Copy>(&mut self, xs: &[T]) -> T {
        xs[self.below(xs.len())]
    }

    /// A value in [−r, r].
    pub fn uniform(&mut self, r: f64) -> f64 {
        (self.word() as f64 / u64::MAX as f64 - 0.5) * 2.0 * r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bytes_first_then_the_generator() {
        let b = [7u8, 1, 2, 3, 4, 5, 6, 7, 8, 200];
        let mut d = Draw::new(&b);
        assert_eq!(d.below(5), 2);
        assert_eq!(d.word(), u64::from_le_bytes([1, 2, 3, 4, 5, 6, 7, 8]));
        assert_eq!(d.below(1000), 200);
        // exhausted: the generator, reproducibly
        let (x, y) = (d.word(), Draw::new(&b).rng.word());
        assert_eq!(x, y);
        assert!(Draw::new(&[]).below(3) < 3);
    }
}
