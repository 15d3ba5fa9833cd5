//! The parse of a piece on the best instruction set: stage 1, where the
//! separators are, 64 bytes at a time, and stage 2's field converter.
//!
//! A table's lines are fields separated by one byte `d` and ended by
//! `\n`. Reading a field to find where the next one starts makes every
//! field wait for the one before it. Here the positions of every `d` and
//! `\n` of a window of text are found first, as in the first stage of
//! simdjson: each 64-byte block becomes a 64-bit mask (bit `i` set when
//! byte `i` is `d` or `\n`), and the set bits of the mask become positions
//! (`trailing_zeros`, then clear the lowest bit) written eight at a time
//! whatever their number, so that no branch depends on how many a block
//! holds. The parser of the fields (stage 2, `line.rs`) then knows where
//! each field starts and ends before it reads it, and converts it knowing
//! its length ([`known_sse`], or `number::known` without AVX2).
//!
//! The mask is computed with AVX2 (two 32-byte compares per separator and
//! a `movemask`) when the processor has it, else a word at a time (SWAR:
//! an exact zero-byte test per word, its top bits gathered by one
//! multiplication). The AVX2 build also prefetches the text two windows
//! ahead, so that stage 2 works on one window while the next arrives.
//! Both builds give the same positions and the same values (exact, as
//! strtod's): tests check it.
//!
//! This module holds the text parser's only `unsafe`: the unaligned vector
//! loads (a block, a field, a shuffle from [`CONTROL`]) and the call of the AVX2 build after the run-time check that the
//! processor has AVX2, BMI1, POPCNT and FMA (as in `allan::simd`).
#![allow(unsafe_code)]
// The mask and the flattening are forced inline into each build: as calls
// they would lose the build's instruction set.
#![allow(clippy::inline_always)]
// The vector loads are `loadu`, which need no alignment.
#![allow(clippy::cast_ptr_alignment)]

use super::line::{self, Cursor};
use super::number;
use super::Layout;
use crate::Error;

/// Bytes of one block: one bit of a `u64` mask each.
pub(super) const BLOCK: usize = 64;

/// How far ahead of stage 1 the AVX2 build prefetches the text, bytes:
/// two windows of `line.rs`.
const AHEAD: usize = 4 << 10;

/// `b` in every byte of a word.
#[inline(always)]
fn splat(b: u8) -> u64 {
    u64::from(b) * 0x0101_0101_0101_0101
}

/// The top bit of every byte of `w` that equals `b` (exact: no byte
/// carries into the next).
#[inline(always)]
fn equal_bytes(w: u64, b: u8) -> u64 {
    const LOW: u64 = 0x7F7F_7F7F_7F7F_7F7F;
    let x = w ^ splat(b);
    // (x & 0x7F) + 0x7F reaches the top bit when the low seven bits are not
    // all zero; with x's own top bit, when x != 0.
    !(((x & LOW) + LOW) | x) & !LOW
}

/// The top bits of the eight bytes of `m` (only top bits set) as eight
/// bits, byte `i` to bit `i`: one multiplication moves bit `8i + 7` to bit
/// `56 + i`, with no two partial products on the same bit.
#[inline(always)]
fn gather(m: u64) -> u64 {
    (m >> 7).wrapping_mul(0x0102_0408_1020_4080) >> 56
}

/// The mask of `block`, a word at a time: bit `i` for byte `i` equal to
/// `d` or `\n`.
#[inline(always)]
fn mask_scalar(block: &[u8; BLOCK], d: u8) -> u64 {
    let mut m = 0;
    for (i, w) in block.chunks_exact(8).enumerate() {
        let w = u64::from_le_bytes(w.try_into().unwrap_or([0; 8]));
        m |= gather(equal_bytes(w, d) | equal_bytes(w, b'\n')) << (8 * i);
    }
    m
}

/// The mask of `block` with AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn mask_avx2(block: &[u8; BLOCK], d: u8) -> u64 {
    use std::arch::x86_64::{
        __m256i, _mm256_cmpeq_epi8, _mm256_loadu_si256, _mm256_movemask_epi8, _mm256_or_si256,
        _mm256_set1_epi8, _mm_prefetch, _MM_HINT_T0,
    };
    // The text stage 1 reads next: stage 2 then works on this window while
    // the memory fetches the next (a hint, which never faults).
    let ahead = block.as_ptr().wrapping_add(AHEAD).cast::<i8>();
    _mm_prefetch::<_MM_HINT_T0>(ahead);
    let p = block.as_ptr().cast::<__m256i>();
    // SAFETY: `block` is 64 readable bytes, the two loads read bytes 0..32
    // and 32..64 of it, and `loadu` needs no alignment.
    let (lo, hi) = unsafe { (_mm256_loadu_si256(p), _mm256_loadu_si256(p.add(1))) };
    let (dv, nl) = (_mm256_set1_epi8(d as i8), _mm256_set1_epi8(b'\n' as i8));
    let bits = |v| {
        let hit = _mm256_or_si256(_mm256_cmpeq_epi8(v, dv), _mm256_cmpeq_epi8(v, nl));
        u64::from(_mm256_movemask_epi8(hit) as u32)
    };
    bits(lo) | bits(hi) << 32
}

/// Write the positions of the set bits of `m`, plus `base`, to
/// `out[n..]`; the new count. Eight are written at a time, whatever `m`
/// holds (the slots past the count are overwritten later), so that the
/// loop runs once for a block of up to eight separators: `out` needs
/// `n + 64` slots.
#[inline(always)]
fn flatten(out: &mut [u32], n: usize, base: u32, mut m: u64) -> usize {
    let count = m.count_ones() as usize;
    let mut at = n;
    loop {
        for slot in &mut out[at..at + 8] {
            *slot = base + m.trailing_zeros();
            m &= m.wrapping_sub(1);
        }
        at += 8;
        if m == 0 {
            return n + count;
        }
    }
}

/// The body of [`index`], with the block mask `mask` (which may also
/// prefetch the text ahead).
#[inline(always)]
fn index_body<M: Fn(&[u8; BLOCK]) -> u64>(
    s: &[u8],
    from: usize,
    to: usize,
    out: &mut [u32],
    mut n: usize,
    mask: M,
) -> usize {
    let mut at = from;
    let whole = from + (to - from) / BLOCK * BLOCK;
    while at < whole {
        let block: &[u8; BLOCK] = s[at..at + BLOCK].try_into().unwrap_or(&[0; BLOCK]);
        n = flatten(out, n, at as u32, mask(block));
        at += BLOCK;
    }
    if at < to {
        // The last bytes, padded with zeros (never a separator: a zero
        // delimiter is refused by the caller).
        let mut block = [0; BLOCK];
        block[..to - at].copy_from_slice(&s[at..to]);
        n = flatten(out, n, at as u32, mask(&block));
    }
    n
}

/// The shuffles of [`known_sse`], `CONTROL[neg << 10 | n << 5 | dp]` for
/// `n` digits (1 to 16) after a sign (`neg`, 0 or 1 byte) whose point is
/// at `dp` (0 to 16; `dp >= neg + n` for none): byte `i` takes text byte
/// `t = neg + k` before the point and `t + 1` from it on, for
/// `k = i + n - 16`, and is zero (top bit set) for `k < 0`, so that the
/// digits end at the top byte with the sign and the point cut out.
#[cfg(target_arch = "x86_64")]
static CONTROL: [[u8; 16]; 1 << 11] = {
    let mut table = [[0x80; 16]; 1 << 11];
    let mut neg = 0;
    while neg <= 1 {
        let mut n = 1;
        while n <= 16 {
            let mut dp = 0;
            while dp <= 16 {
                let mut i = 16 - n;
                while i < 16 {
                    let t = neg + i + n - 16;
                    // (Shapes that cannot occur, n + neg > 16, wrap harmlessly.)
                    table[neg << 10 | n << 5 | dp][i] = ((t + (t >= dp) as usize) & 15) as u8;
                    i += 1;
                }
                dp += 1;
            }
            n += 1;
        }
        neg += 1;
    }
    table
};

/// The number that is exactly the field `s[at..end]` (at most sixteen
/// bytes, its sign included; sixteen bytes of `s` readable from `at`), with
/// SSE4.1 (SSSE3's byte shuffle, SSE4.1's pack): the same values as
/// [`number::known`], in fewer instructions. The field's bytes are
/// compared for the point, the exponent mark and digits at once, the
/// comparisons gathered to 16-bit masks; one shuffle (from [`CONTROL`])
/// cuts out the sign and the point and moves the `n` digits to the top of
/// the sixteen bytes; two multiply-adds, a pack and a multiply-add
/// join them into two eight-digit numbers, and one fused multiply-add the
/// two. Then [`number::scale`] (Clinger), the sign set before it.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
fn known_sse(s: &[u8], at: usize, end: usize) -> Option<f64> {
    use std::arch::x86_64::{
        __m128i, _mm_cmpeq_epi8, _mm_cvtepi32_pd, _mm_cvtsd_f64, _mm_loadu_si128, _mm_madd_epi16,
        _mm_maddubs_epi16, _mm_min_epu8, _mm_movemask_epi8, _mm_or_si128, _mm_packus_epi32,
        _mm_set1_epi16, _mm_set1_epi32, _mm_set1_epi8, _mm_shuffle_epi8, _mm_sub_epi8,
        _mm_unpackhi_pd,
    };
    let len = end.checked_sub(at)?;
    if len == 0 || len > 16 {
        return None;
    }
    let bytes: &[u8; 16] = s.get(at..at + 16)?.try_into().ok()?;
    // SAFETY: `bytes` is 16 readable bytes; `loadu` needs no alignment.
    let v = unsafe { _mm_loadu_si128(bytes.as_ptr().cast::<__m128i>()) };
    let mask = |m: __m128i| _mm_movemask_epi8(m) as u32;
    let d = _mm_sub_epi8(v, _mm_set1_epi8(b'0' as i8));
    let digits = mask(_mm_cmpeq_epi8(_mm_min_epu8(d, _mm_set1_epi8(9)), d));
    let points = mask(_mm_cmpeq_epi8(v, _mm_set1_epi8(b'.' as i8)));
    let marks = mask(_mm_cmpeq_epi8(
        _mm_or_si128(v, _mm_set1_epi8(0x20)),
        _mm_set1_epi8(b'e' as i8),
    ));
    let minus = mask(_mm_cmpeq_epi8(v, _mm_set1_epi8(b'-' as i8))) & 1;
    let neg = minus as usize;
    let ep = (marks | 1 << len).trailing_zeros() as usize;
    let dp = (points | 1 << 16).trailing_zeros() as usize;
    let point = usize::from(dp < ep);
    let n = ep.wrapping_sub(point + neg);
    let run = ((1u32 << ep) - 1) & !(1 << dp) & !minus;
    if n == 0 || n > 16 || run & !digits != 0 {
        return None;
    }
    // neg <= 1, n <= 16 and dp <= 16: the mask only spares a bounds check.
    let control = &CONTROL[(neg << 10 | n << 5 | dp) & 0x7FF];
    // SAFETY: `control` is 16 readable bytes; `loadu` needs no alignment.
    let control = unsafe { _mm_loadu_si128(control.as_ptr().cast::<__m128i>()) };
    let top = _mm_shuffle_epi8(d, control);
    let pairs = _mm_maddubs_epi16(top, _mm_set1_epi16(0x010A));
    let fours = _mm_madd_epi16(pairs, _mm_set1_epi32(0x0001_0064));
    let fours = _mm_packus_epi32(fours, fours);
    // The two eight-digit halves as f64 (exact), joined by one fused
    // multiply-add: exact too below 2^53, the most the caller takes.
    let halves = _mm_cvtepi32_pd(_mm_madd_epi16(fours, _mm_set1_epi32(0x0001_2710)));
    let high = _mm_cvtsd_f64(halves);
    let low = _mm_cvtsd_f64(_mm_unpackhi_pd(halves, halves));
    let mant = high.mul_add(1e8, low);
    let mut exp = (dp.min(ep) + point) as i64 - ep as i64;
    if ep < len {
        exp += number::exponent_part(s, at + ep + 1, end)?;
        if !(-22..=22).contains(&exp) {
            return None;
        }
    }
    // Rounding is monotonic and 2^53 is a float: below it as a float, below
    // it exactly.
    if mant >= 9_007_199_254_740_992.0 {
        return None;
    }
    // The sign before the scaling, off the path after the division: a
    // correctly rounded product or quotient is symmetric in the sign.
    let signed = f64::from_bits(mant.to_bits() | u64::from(minus) << 63);
    Some(number::scale(signed, exp, false))
}

#[cfg(target_arch = "x86_64")]
fn has_avx2() -> bool {
    use std::sync::OnceLock;
    static HAS: OnceLock<bool> = OnceLock::new();
    *HAS.get_or_init(|| {
        is_x86_feature_detected!("avx2")
            && is_x86_feature_detected!("bmi1")
            && is_x86_feature_detected!("popcnt")
            && is_x86_feature_detected!("fma")
    })
}

#[cfg(all(test, target_arch = "x86_64"))]
#[target_feature(enable = "avx2,bmi1,popcnt")]
fn index_avx2(s: &[u8], from: usize, to: usize, d: u8, out: &mut [u32], n: usize) -> usize {
    // The closure has this function's instruction set: the mask inlines.
    index_body(s, from, to, out, n, |block| mask_avx2(block, d))
}

/// Append the positions in `s` (below 2^32) of every `d` and `\n` of
/// `s[from..to]` to the `n` already in `out`, in order; the new count.
/// `out` needs `n + (to - from) + 64` slots; `d` must not be 0.
#[cfg(test)]
fn index(s: &[u8], from: usize, to: usize, d: u8, out: &mut [u32], n: usize) -> usize {
    #[cfg(target_arch = "x86_64")]
    if has_avx2() {
        // SAFETY: the processor reported AVX2, BMI1, POPCNT and FMA just above.
        return unsafe { index_avx2(s, from, to, d, out, n) };
    }
    index_body(s, from, to, out, n, |block| mask_scalar(block, d))
}

/// The AVX2 build of [`line::indexed`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,bmi1,popcnt,fma")]
fn indexed_avx2(
    piece: &[u8],
    d: u8,
    layout: &Layout,
    cols: &mut [&mut [f64]],
    at: &mut Cursor,
) -> Result<usize, Error> {
    // The closures have this function's instruction set: they inline.
    line::indexed(
        piece,
        d,
        layout,
        cols,
        at,
        |s, from, to, out, n| index_body(s, from, to, out, n, |block| mask_avx2(block, d)),
        |s, start, end| known_sse(s, start, end),
    )
}

/// Stage 1 and 2 of a piece ([`line::indexed`]) on the best instruction
/// set: AVX2 masks and the SSE4.1 converter, or the word-at-a-time ones.
pub(super) fn parse_indexed(
    piece: &[u8],
    d: u8,
    layout: &Layout,
    cols: &mut [&mut [f64]],
    at: &mut Cursor,
) -> Result<usize, Error> {
    #[cfg(target_arch = "x86_64")]
    if has_avx2() {
        // SAFETY: the processor reported AVX2, BMI1, POPCNT and FMA just above.
        return unsafe { indexed_avx2(piece, d, layout, cols, at) };
    }
    line::indexed(
        piece,
        d,
        layout,
        cols,
        at,
        |s, from, to, out, n| index_body(s, from, to, out, n, |block| mask_scalar(block, d)),
        number::known,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::text::tests::random_field;
    use crate::text::Delimiter;

    /// Both converters of a field that ends at `text.len()`, followed by
    /// more fields (so sixteen bytes are readable).
    fn converters(text: &str) -> (Option<u64>, Option<u64>) {
        let padded = format!("{text},0.000783978152,-0.00118475254\n");
        let s = padded.as_bytes();
        let scalar = number::known(s, 0, text.len()).map(f64::to_bits);
        #[cfg(target_arch = "x86_64")]
        if has_avx2() {
            // SAFETY: the processor reported AVX2 and FMA just above.
            let sse = unsafe { known_sse(s, 0, text.len()) }.map(f64::to_bits);
            return (scalar, sse);
        }
        (scalar, scalar)
    }

    #[test]
    fn both_converters_give_strtods_bits_or_leave_the_field() {
        let mut x = 0x0DDB_1A5E_5BAD_5EED;
        let mut taken = 0;
        for _ in 0..300_000 {
            let text = random_field(&mut x);
            let (scalar, sse) = converters(&text);
            assert_eq!(scalar, sse, "{text}");
            if let Some(bits) = scalar {
                let want: f64 = text.parse().unwrap();
                assert_eq!(bits, want.to_bits(), "{text}");
                taken += 1;
            }
        }
        // Most shapes are the converters' own (the rest: long, huge, `+`, `nan`).
        assert!(taken > 150_000, "{taken}");
    }

    #[test]
    fn the_converters_take_the_common_shapes_and_refuse_the_rest() {
        for text in [
            "0",
            "-0",
            "7",
            "-7.",
            ".5",
            "-.5",
            "0.000783978152",
            "-0.000289581096",
            "8.72664626e-05",
            "-8.72664626E+05",
            "9999.99",
            "1e22",
            "1e-22",
            "1.5e0",
            "123456789012345",
            "1234567890123456",
            "0.12345678901234",
            "-9.81e-3",
            "4.5e+003",
        ] {
            let (scalar, sse) = converters(text);
            let want: f64 = text.parse().unwrap();
            assert_eq!(scalar, Some(want.to_bits()), "{text}");
            assert_eq!(sse, scalar, "{text}");
        }
        for text in [
            "",
            "-",
            ".",
            "-.",
            "e5",
            "1e",
            "1e-",
            "1e+",
            "1e1234",
            "1.2.3",
            "1..2",
            "+1",
            "--1",
            "1-",
            "nan",
            "inf",
            "12345678901234567",
            "9007199254740993",
            "1e23",
            "1e-23",
            "0.1234567890123456",
            "0.1e-22",
            "1 ",
            " 1",
            "1x",
            "0x10",
            "1_0",
            "1,5",
        ] {
            assert_eq!(converters(text), (None, None), "{text}");
        }
    }

    #[test]
    fn every_build_parses_a_piece_to_the_same_rows() {
        let mut x = 0x1234_5678_9ABC_DEF1;
        let mut text = String::new();
        for i in 0..20_000 {
            let line: Vec<String> = (0..4).map(|_| random_field(&mut x)).collect();
            text.push_str(&line.join(","));
            text.push_str(if i % 7 == 0 { "\r\n" } else { "\n" });
        }
        let s = text.as_bytes();
        let layout = Layout {
            delimiter: Delimiter::Byte(b','),
            columns: 4,
            trailing: false,
        };
        let run = |best: bool| {
            let mut store = vec![0.0; 4 * 20_000];
            let mut cols: Vec<&mut [f64]> = store.chunks_mut(20_000).collect();
            let mut at = Cursor {
                row: 0,
                line: 1,
                nonfinite: 0,
            };
            let pos = if best {
                parse_indexed(s, b',', &layout, &mut cols, &mut at)
            } else {
                line::indexed(
                    s,
                    b',',
                    &layout,
                    &mut cols,
                    &mut at,
                    |s, from, to, out, n| {
                        index_body(s, from, to, out, n, |block| mask_scalar(block, b','))
                    },
                    number::known,
                )
            }
            .unwrap();
            (
                pos,
                at.row,
                at.nonfinite,
                store.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            )
        };
        let (best, scalar) = (run(true), run(false));
        assert_eq!(best.0, s.len());
        assert_eq!(best.1, 20_000);
        assert_eq!(best, scalar);
    }

    fn want(s: &[u8], from: usize, to: usize, d: u8) -> Vec<u32> {
        (from..to)
            .filter(|&i| s[i] == d || s[i] == b'\n')
            .map(|i| i as u32)
            .collect()
    }

    #[test]
    fn both_masks_find_every_separator_and_nothing_else() {
        // Every byte value next to the delimiter and the line end, at every
        // offset of a block and across blocks, in windows of every length.
        let mut s: Vec<u8> = (0..=255u8).collect();
        s.extend(b",\n,,\n\n1.5,-2e-3\n".repeat(9));
        s.extend((0..=255u8).rev());
        for d in [b',', b';', b'\t', b' ', 0x80, 0xFF] {
            for from in [0, 1, 7, 63, 64, 65] {
                for to in [from, from + 1, from + 63, from + 64, from + 130, s.len()] {
                    let to = to.min(s.len());
                    let mut out = vec![0; to - from + 64];
                    let n = index_body(&s, from, to, &mut out, 0, |b| mask_scalar(b, d));
                    assert_eq!(
                        &out[..n],
                        want(&s, from, to, d).as_slice(),
                        "{d} {from}..{to}"
                    );
                    let mut fast = vec![0; to - from + 64];
                    let m = index(&s, from, to, d, &mut fast, 0);
                    assert_eq!(&fast[..m], &out[..n], "{d} {from}..{to}");
                }
            }
        }
    }

    #[test]
    fn a_block_of_separators_only() {
        let s = [b','; 200];
        let mut out = vec![0; 200 + 64 + 3];
        let n = index(&s, 0, 200, b',', &mut out, 3);
        assert_eq!(n, 203);
        assert!(out[3..n].iter().zip(0..).all(|(&p, i)| p == i));
    }
}
