//! Seeded random streams: one `Xoshiro256++` generator per (seed, channel,
//! run), so that a channel's or a Monte Carlo run's numbers depend only on
//! those three integers, never on how many threads share the work or in
//! which order they pick it up.
//!
//! The key is hashed with `SplitMix64` (Steele, Lea & Flood 2014), whose
//! outputs seed the generator (Blackman & Vigna 2021) the way its authors
//! recommend.

use rand::SeedableRng;
pub use rand_xoshiro::Xoshiro256PlusPlus as Stream;

/// One step of `SplitMix64`: a bijective 64-bit mixer.
#[must_use]
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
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
    fn streams_repeat_and_differ() {
        let draw = |s: &mut Stream| (0..4).map(|_| s.random::<u64>()).collect::<Vec<_>>();
        assert_eq!(draw(&mut stream(7, 0, 0)), draw(&mut stream(7, 0, 0)));
        assert_ne!(draw(&mut stream(7, 0, 0)), draw(&mut stream(7, 1, 0)));
        assert_ne!(draw(&mut stream(7, 0, 0)), draw(&mut stream(7, 0, 1)));
        assert_ne!(draw(&mut stream(7, 1, 0)), draw(&mut stream(7, 0, 1)));
        assert_ne!(draw(&mut stream(7, 0, 0)), draw(&mut stream(8, 0, 0)));
    }
}
