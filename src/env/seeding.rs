//! Gymnasium-compatible seeding: a port of numpy's `SeedSequence` and `PCG64` bit generator.
//!
//! Gymnasium's `env.reset(seed=s)` builds `np.random.Generator(np.random.PCG64(np.random.SeedSequence(s)))`
//! and draws the initial state with `Generator.uniform`. Reproducing those few pieces bit for bit lets a
//! Clausal environment start from exactly the state Gymnasium would, so traces recorded from Gymnasium are
//! test oracles for the physics.

use serde::{Deserialize, Serialize};

/// Number of 32-bit words in the entropy pool of numpy's `SeedSequence`.
const POOL_SIZE: usize = 4;
const INIT_A: u32 = 0x43b0_d7e5;
const MULT_A: u32 = 0x931e_8875;
const INIT_B: u32 = 0x8b51_f9dd;
const MULT_B: u32 = 0x58f3_8ded;
const MIX_MULT_L: u32 = 0xca01_f9dd;
const MIX_MULT_R: u32 = 0x4973_f715;
const XSHIFT: u32 = 16;

/// numpy's `SeedSequence` for a non-negative integer seed (no spawn key): a hashed pool of four words.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SeedSequence {
    /// The mixed entropy pool that `generate_state` cycles through.
    pool: [u32; POOL_SIZE],
}

/// Hash-mixes one word with a running hash constant (numpy's `hashmix`).
fn hashmix(value: u32, hash_const: &mut u32) -> u32 {
    let mut value = value ^ *hash_const;
    *hash_const = hash_const.wrapping_mul(MULT_A);
    value = value.wrapping_mul(*hash_const);
    value ^ (value >> XSHIFT)
}

/// Combines two words (numpy's `mix`).
fn mix(x: u32, y: u32) -> u32 {
    let result = MIX_MULT_L
        .wrapping_mul(x)
        .wrapping_sub(MIX_MULT_R.wrapping_mul(y));
    result ^ (result >> XSHIFT)
}

impl SeedSequence {
    /// Builds the sequence numpy builds for `SeedSequence(seed)`.
    pub fn new(seed: u64) -> Self {
        // numpy splits an integer into little-endian 32-bit words; zero is one word.
        let entropy: Vec<u32> = if seed >> 32 == 0 {
            vec![seed as u32]
        } else {
            vec![seed as u32, (seed >> 32) as u32]
        };
        let mut hash_const = INIT_A;
        let mut pool = [0u32; POOL_SIZE];
        for (i, word) in pool.iter_mut().enumerate() {
            *word = hashmix(entropy.get(i).copied().unwrap_or(0), &mut hash_const);
        }
        for src in 0..POOL_SIZE {
            for dst in 0..POOL_SIZE {
                if src != dst {
                    pool[dst] = mix(pool[dst], hashmix(pool[src], &mut hash_const));
                }
            }
        }
        // Entropy beyond the pool size is impossible for a u64 seed, so there is no further mixing.
        Self { pool }
    }

    /// numpy's `generate_state(n_words, np.uint32)`.
    pub fn generate_u32(&self, n_words: usize) -> Vec<u32> {
        let mut hash_const = INIT_B;
        (0..n_words)
            .map(|i| {
                let mut value = self.pool[i % POOL_SIZE] ^ hash_const;
                hash_const = hash_const.wrapping_mul(MULT_B);
                value = value.wrapping_mul(hash_const);
                value ^ (value >> XSHIFT)
            })
            .collect()
    }

    /// numpy's `generate_state(n_words, np.uint64)`: pairs of 32-bit words, low word first.
    pub fn generate_u64(&self, n_words: usize) -> Vec<u64> {
        self.generate_u32(2 * n_words)
            .chunks_exact(2)
            .map(|pair| u64::from(pair[0]) | (u64::from(pair[1]) << 32))
            .collect()
    }
}

/// PCG's default 128-bit LCG multiplier.
const PCG_MULTIPLIER: u128 = 0x2360_ed05_1fc6_5da4_4385_df64_9fcc_f645;

/// numpy's `PCG64` bit generator (PCG XSL-RR 128/64) with the draws Gymnasium's resets use.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct NumpyRng {
    /// The 128-bit LCG state.
    #[serde(with = "u128_text")]
    state: u128,
    /// The LCG increment (always odd).
    #[serde(with = "u128_text")]
    inc: u128,
}

/// 128-bit integers as decimal strings: JSON numbers (and `serde_json::Value`) stop at 64 bits.
mod u128_text {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &u128, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&v.to_string())
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<u128, D::Error> {
        let text = <std::borrow::Cow<'de, str>>::deserialize(d)?;
        text.parse().map_err(serde::de::Error::custom)
    }
}

impl NumpyRng {
    /// The generator `np.random.default_rng(seed)` (and Gymnasium's `np_random(seed)`) starts with.
    pub fn from_seed(seed: u64) -> Self {
        let words = SeedSequence::new(seed).generate_u64(4);
        let init_state = (u128::from(words[0]) << 64) | u128::from(words[1]);
        let init_seq = (u128::from(words[2]) << 64) | u128::from(words[3]);
        let mut rng = Self {
            state: 0,
            inc: (init_seq << 1) | 1,
        };
        rng.step();
        rng.state = rng.state.wrapping_add(init_state);
        rng.step();
        rng
    }

    /// The raw 128-bit state and increment, as numpy's `PCG64().state` reports them.
    pub fn raw_state(&self) -> (u128, u128) {
        (self.state, self.inc)
    }

    fn step(&mut self) {
        self.state = self
            .state
            .wrapping_mul(PCG_MULTIPLIER)
            .wrapping_add(self.inc);
    }

    /// The next 64-bit output (numpy's `random_raw()`).
    pub fn next_u64(&mut self) -> u64 {
        self.step();
        let xored = ((self.state >> 64) as u64) ^ (self.state as u64);
        xored.rotate_right((self.state >> 122) as u32)
    }

    /// A double in [0, 1) the way numpy makes one: the top 53 bits of a draw, times 2⁻⁵³.
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / 9_007_199_254_740_992.0)
    }

    /// `Generator.uniform(low, high)`: `low + (high - low) * next_f64()`, in numpy's order of operations.
    pub fn uniform(&mut self, low: f64, high: f64) -> f64 {
        let range = high - low;
        low + range * self.next_f64()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn double_uses_top_53_bits() {
        let mut a = NumpyRng::from_seed(7);
        let mut b = a.clone();
        let raw = a.next_u64();
        assert_eq!(b.next_f64(), (raw >> 11) as f64 / 2f64.powi(53));
    }

    #[test]
    fn distinct_seeds_give_distinct_streams() {
        let mut a = NumpyRng::from_seed(0);
        let mut b = NumpyRng::from_seed(1);
        assert_ne!(a.next_u64(), b.next_u64());
    }
}
