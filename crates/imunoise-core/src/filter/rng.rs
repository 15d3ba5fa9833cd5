//! Seeded random streams: one `Xoshiro256++` generator per (seed, channel,
//! run), so that a channel's or a Monte Carlo run's numbers depend only on
//! those three integers, never on how many threads share the work or in
//! which order they pick it up.
//!
//! The key is hashed with `SplitMix64` (Steele, Lea & Flood 2014), whose
//! outputs seed the generator (Blackman & Vigna 2021) the way its authors
//! recommend.
//!
//! For bulk draws (the particle filter's normals) a run also keeps
//! [`Lanes`]: [`LANES`] more Xoshiro256++ generators, seeded from its
//! stream the same way and stepped in lockstep, so that the serial
//! recurrence of one generator becomes one SIMD recurrence over eight.

use rand::{RngCore, SeedableRng};
pub use rand_xoshiro::Xoshiro256PlusPlus as Stream;

/// Number of generators in [`Lanes`].
pub const LANES: usize = 8;

/// `LANES` Xoshiro256++ generators, state word `k` of lane `l` in
/// `s[k][l]` (structure of arrays, so that one step of all lanes is a few
/// vector instructions).
#[derive(Debug, Clone)]
pub struct Lanes {
    pub(super) s: [[u64; LANES]; 4],
}

impl Lanes {
    /// Seeds lane `l` from the `l`-th word `key` drawn from `rng`: its state
    /// is the `SplitMix64` sequence from `key` (`splitmix64(key + j G)`,
    /// `j = 0..4`, `G` the golden-ratio increment), as `seed_from_u64`
    /// seeds a generator. Takes `LANES` words from `rng`.
    #[must_use]
    pub fn from_stream(rng: &mut Stream) -> Lanes {
        let mut s = [[0u64; LANES]; 4];
        for l in 0..LANES {
            let key = rng.next_u64();
            for (j, row) in s.iter_mut().enumerate() {
                row[l] = splitmix64(key.wrapping_add((j as u64).wrapping_mul(GOLDEN)));
            }
        }
        Lanes { s }
    }

    /// Fills `out` (a multiple of `LANES` long) with the lanes' next
    /// outputs, interleaved: `out[LANES i + l]` is lane `l`'s `i`-th.
    /// Xoshiro256++: output `rotl(s0 + s3, 23) + s0`, then the linear step.
    /// In vector registers where the processor has them (the compiler does
    /// not vectorise this loop by itself; see [`super::simd`]); the same
    /// numbers on every instruction set.
    pub fn fill(&mut self, out: &mut [u64]) {
        super::simd::fill_lanes(self, out);
    }

    /// [`Lanes::fill`] in portable code.
    pub(super) fn fill_portable(&mut self, out: &mut [u64]) {
        debug_assert!(out.len().is_multiple_of(LANES));
        let [mut s0, mut s1, mut s2, mut s3] = self.s;
        for chunk in out.chunks_exact_mut(LANES) {
            for l in 0..LANES {
                chunk[l] = s0[l]
                    .wrapping_add(s3[l])
                    .rotate_left(23)
                    .wrapping_add(s0[l]);
                let t = s1[l] << 17;
                s2[l] ^= s0[l];
                s3[l] ^= s1[l];
                s1[l] ^= s2[l];
                s0[l] ^= s3[l];
                s2[l] ^= t;
                s3[l] = s3[l].rotate_left(45);
            }
        }
        self.s = [s0, s1, s2, s3];
    }
}

/// The `SplitMix64` increment, `2^64 / golden ratio`.
const GOLDEN: u64 = 0x9E37_79B9_7F4A_7C15;

/// One step of `SplitMix64`: a bijective 64-bit mixer.
#[must_use]
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(GOLDEN);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The generator of channel `channel`, Monte Carlo run `run`, under `seed`.
#[must_use]
pub fn stream(seed: u64, channel: u64, run: u64) -> Stream {
    let key = splitmix64(splitmix64(splitmix64(seed) ^ channel) ^ run.rotate_left(32));
    Stream::seed_from_u64(key)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn lanes_are_xoshiro256plusplus_generators() {
        // Each lane equals rand_xoshiro's generator started from the same
        // state (from_seed reads the four words little-endian).
        let mut s = stream(11, 2, 3);
        let mut lanes = Lanes::from_stream(&mut s);
        let mut refs: Vec<Stream> = (0..LANES)
            .map(|l| {
                let mut seed = [0u8; 32];
                for j in 0..4 {
                    seed[8 * j..8 * j + 8].copy_from_slice(&lanes.s[j][l].to_le_bytes());
                }
                Stream::from_seed(seed)
            })
            .collect();
        let mut out = vec![0u64; LANES * 100];
        for _ in 0..3 {
            lanes.fill(&mut out);
            for (i, chunk) in out.chunks_exact(LANES).enumerate() {
                for (l, r) in refs.iter_mut().enumerate() {
                    assert_eq!(chunk[l], r.next_u64(), "lane {l}, draw {i}");
                }
            }
        }
        // The seeding is SplitMix64 from the stream's next words, and the
        // lanes differ from each other and from the stream.
        let mut t = stream(11, 2, 3);
        let key = t.next_u64();
        assert_eq!(
            Lanes::from_stream(&mut stream(11, 2, 3)).s[1][0],
            splitmix64(key.wrapping_add(GOLDEN))
        );
        let first: Vec<u64> = out[..LANES].to_vec();
        let mut sorted = first.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), LANES);
        assert!(!first.contains(&s.next_u64()));
    }

    #[test]
    fn streams_repeat_and_differ() {
        let draw = |s: &mut Stream| (0..4).map(|_| s.random::<u64>()).collect::<Vec<_>>();
        assert_eq!(draw(&mut stream(7, 0, 0)), draw(&mut stream(7, 0, 0)));
        assert_ne!(draw(&mut stream(7, 0, 0)), draw(&mut stream(7, 1, 0)));
        assert_ne!(draw(&mut stream(7, 0, 0)), draw(&mut stream(7, 0, 1)));
        assert_ne!(draw(&mut stream(7, 1, 0)), draw(&mut stream(7, 0, 1)));
        assert_ne!(draw(&mut stream(7, 0, 0)), draw(&mut stream(8, 0, 0)));
    }
}
