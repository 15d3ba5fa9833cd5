//! One decimal number, fast: Clinger's exact path for the short decimals
//! that loggers print, `fast-float2` for everything else.
//!
//! A number `[+-]digits[.digits][(e|E)[+-]digits]` whose significant
//! digits fit in 19 (so in a `u64`), whose value is at most 2^53 before
//! scaling and whose decimal exponent is within +-22 is `m * 10^e` or
//! `m / 10^-e` with both operands exact in `f64`: one correctly rounded
//! operation, the same `f64` as `strtod` gives. Anything else (more
//! digits, large exponents, `nan`, `inf`) goes to `fast-float2`, which is
//! correctly rounded too.
//!
//! The digits are read a word at a time (SWAR: eight bytes as one `u64`).
//! The common shapes (`-0.0123456789`, `8.72664626e-05`, `9999.99`: at
//! most sixteen digits, of which at most seven before the point) take
//! [`words`]: the point is cut out of the first word, so that the digits
//! are one run over two words, whose length is found with one bit trick
//! per word and whose value takes three multiplications per word, with no
//! loop over the digits and so no branch that depends on how long the
//! number is (a mispredicted loop exit costs as much as the rest of a
//! field). `0.` and `-0.` skip the cut. Longer numbers, a `+` sign and the
//! last bytes of a piece take the digit-by-digit [`fast_path`].
//!
//! When the field's end is known (stage 2 of the parse, after
//! `super::simd` found the separators), [`known`] converts it without
//! looking for its end: the point and the exponent mark are found in one
//! `u128`, the point cut out, the digits shifted to the top and converted
//! as two words (the processor without AVX2; with it, the same shapes go
//! through `simd::known_sse`, which gives the same bits). Both leave every
//! other field to [`parse_field`].
//!
//! On the 1e6-row, 7-column `%.9g` log of `benchmarks/read_small.py`, one
//! core parses a field in about 13 ns this way (was 21 ns digit by digit),
//! about 9.5 ns with the two stages and the SSE4.1 converter.
// The helpers of a field are forced inline: as plain `#[inline]` the
// compiler keeps some of them as calls, and the parse of a 1e6-row log
// takes a quarter longer (benchmarks/read_small.py).
#![allow(clippy::inline_always)]

/// Exact powers of ten in `f64`.
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// Exact powers of ten in `u64`, up to the most digits a word part adds.
const POW10_U64: [u64; 9] = [
    1,
    10,
    100,
    1_000,
    10_000,
    100_000,
    1_000_000,
    10_000_000,
    100_000_000,
];

/// `'0'` in every byte of a word.
const ZEROS: u64 = 0x3030_3030_3030_3030;
/// The top bit of every byte.
const TOPS: u64 = 0x8080_8080_8080_8080;

/// The number starting at `s[at]` and where it ends, or None if none
/// starts there.
#[inline(always)]
pub(super) fn parse_number(s: &[u8], at: usize) -> Option<(f64, usize)> {
    parse_field(s, at).map(|(v, end, _, _)| (v, end))
}

/// [`parse_number`], the byte after the number (0 at the end of `s`), and
/// whether the value may be non-finite: the word path has the byte in a
/// register already, which saves the caller a load and a bounds check per
/// field, and its values are always finite (at most 2^53 times at most
/// 10^22), so only the general path's need a look.
#[inline(always)]
pub(super) fn parse_field(s: &[u8], at: usize) -> Option<(f64, usize, u8, bool)> {
    match words(s, at) {
        Some((v, end, term)) => Some((v, end, term, false)),
        None => general(s, at).map(|(v, end)| (v, end, s.get(end).copied().unwrap_or(0), true)),
    }
}

/// The byte `k` (0 to 7) of the word `t` (`w ^ '0'`), as it was in the text.
#[inline(always)]
fn byte(t: u64, k: usize) -> u8 {
    (t >> (8 * k)) as u8 ^ b'0'
}

/// Every other number: digit by digit, then `fast-float2`.
#[cold]
#[inline(never)]
fn general(s: &[u8], at: usize) -> Option<(f64, usize)> {
    fast_path(s, at).or_else(|| {
        fast_float2::parse_partial::<f64, _>(&s[at..])
            .ok()
            .map(|(v, used)| (v, at + used))
    })
}

/// The eight bytes `s[i..i + 8]` as one word, the first byte lowest.
#[inline(always)]
fn word(s: &[u8], i: usize) -> Option<u64> {
    Some(u64::from_le_bytes(s.get(i..i + 8)?.try_into().ok()?))
}

/// The bytes of `t` (`w ^ '0'`: digits are 0..=9) that are not digits,
/// as the top bit of each: a byte is not a digit when its top bit is set
/// or its low seven bits plus `128 - 10` reach the top bit (no byte
/// carries into the next, so every byte is judged exactly).
#[inline(always)]
fn non_digits(t: u64) -> u64 {
    (((t & !TOPS) + 0x7676_7676_7676_7676) | t) & TOPS
}

/// How many digits lead `t` (0 to 8): the bytes before the first non-digit.
#[inline(always)]
fn leading(t: u64) -> usize {
    (non_digits(t).trailing_zeros() / 8) as usize
}

/// The value of the first `n` digits of `t` (0 to 8): shifted left by the
/// bytes after them, they are the low digits of an eight-digit number.
#[inline(always)]
fn value(t: u64, n: usize) -> u64 {
    swar(t.checked_shl(64 - 8 * n as u32).unwrap_or(0))
}

/// The eight-digit number whose digits (0..=9, the most significant
/// first) are the bytes of `v`, lowest byte first: three multiplications,
/// each joining neighbours (digits into pairs, pairs into fours, fours
/// into the eight), the shift after each dropping the lower partial sums.
#[inline(always)]
fn swar(v: u64) -> u64 {
    let v = v.wrapping_mul(10 << 8 | 1) >> 8;
    let v = (v & 0x00FF_00FF_00FF_00FF).wrapping_mul(100 << 16 | 1) >> 16;
    (v & 0x0000_FFFF_0000_FFFF).wrapping_mul(10_000 << 32 | 1) >> 32
}

/// `(-1)^neg * mant * 10^exp` for `mant <= 2^53` and `|exp| <= 22`: one
/// correctly rounded operation on two exact operands (Clinger).
#[inline(always)]
pub(super) fn exact(mant: u64, exp: i64, neg: bool) -> f64 {
    // mant <= 2^53: as a signed integer, one conversion instruction.
    scale(mant as i64 as f64, exp, neg)
}

/// [`exact`] of a mantissa already in an `f64` (an integer, at most 2^53,
/// so exact).
#[inline(always)]
pub(super) fn scale(m: f64, exp: i64, neg: bool) -> f64 {
    let v = if exp < 0 {
        m / POW10[(-exp) as usize]
    } else {
        m * POW10[exp as usize]
    };
    // The sign as a bit, not a branch: half the numbers of a log are
    // negative, at random, so a branch on it mispredicts every other field.
    f64::from_bits(v.to_bits() | u64::from(neg) << 63)
}

/// The exponent part `[+-]?d{1,3}` that is exactly `s[i..end]` (the
/// bytes after the mark `e`), or None (then the general reader decides).
#[inline(always)]
pub(super) fn exponent_part(s: &[u8], i: usize, end: usize) -> Option<i64> {
    let rest = end.checked_sub(i)?;
    let r = word(s, i)?;
    let sign = r as u8;
    let signed = usize::from(sign == b'-' || sign == b'+');
    let digits = rest.checked_sub(signed)?;
    let t = (r >> (8 * signed)) ^ ZEROS;
    if digits == 0 || digits > 3 || leading(t) < digits {
        return None;
    }
    let e = value(t, digits) as i64;
    Some(if sign == b'-' { -e } else { e })
}

/// `b` in every byte of a 16-byte value.
#[inline(always)]
const fn splat16(b: u8) -> u128 {
    b as u128 * 0x0101_0101_0101_0101_0101_0101_0101_0101
}

/// The top bit of every byte of `x` that is 0 (exact: no byte carries
/// into the next).
#[inline(always)]
fn zero_bytes16(x: u128) -> u128 {
    let low = splat16(0x7F);
    !(((x & low) + low) | x) & !low
}

/// The index of the first byte flagged in `m` (top bits only), 16 if none.
#[inline(always)]
fn first16(m: u128) -> usize {
    (m.trailing_zeros() / 8) as usize
}

/// The low `n` bytes of a 16-byte value all set (`n` from 0 to 16).
#[inline(always)]
fn low_bytes16(n: usize) -> u128 {
    u128::MAX
        .checked_shl(8 * n as u32)
        .map_or(u128::MAX, |high| !high)
}

/// The number that is exactly the field `s[at..end]`, for a field of at
/// most sixteen bytes (its sign included), with at least sixteen bytes of
/// `s` after the sign: the common shapes of a log, converted knowing where the
/// field ends (stage 2 of the parse, after [`super::simd`] found the
/// separators). None for anything else (then [`parse_field`] decides).
///
/// The sixteen bytes after the sign are one `u128`. The exponent mark
/// (`e`, `E`) and the point are found by a zero-byte test each; the point
/// is cut out (the bytes above it moved down one); the digits, now one
/// run of `n` bytes, are shifted to the top of the `u128`, so that its two
/// halves are two eight-digit numbers (the bytes past the digits are
/// shifted out), converted by three multiplications each. No step
/// branches on the number's length or shape, except on whether it has an
/// exponent part. The value is then [`exact`] (Clinger), as strtod's.
#[inline(always)]
pub(super) fn known(s: &[u8], at: usize, end: usize) -> Option<f64> {
    let neg = *s.get(at)? == b'-';
    let p = at + usize::from(neg);
    let len = end.checked_sub(p)?;
    if len == 0 || end - at > 16 {
        return None;
    }
    let x = u128::from_le_bytes(s.get(p..p + 16)?.try_into().ok()?);
    // The mantissa is bytes 0..ep; its point (if any) at dp < ep.
    let ep = first16(zero_bytes16((x | splat16(0x20)) ^ splat16(b'e'))).min(len);
    let dp = first16(zero_bytes16(x ^ splat16(b'.'))).min(ep);
    let point = usize::from(dp < ep);
    let n = ep - point;
    let t = x ^ splat16(b'0');
    let below = low_bytes16(dp);
    let cut = (t & below) | ((t >> 8) & !below);
    // Every byte of the run a digit: 0..=9 after the xor, so below 128 and
    // not reaching the top bit when 128 - 10 is added.
    let non_digits = (((cut & !splat16(0x80)) + splat16(0x76)) | cut) & splat16(0x80);
    if n == 0 || non_digits & low_bytes16(n) != 0 {
        return None;
    }
    let run = cut << (8 * (16 - n));
    let mant = swar(run as u64) * 100_000_000 + swar((run >> 64) as u64);
    let mut exp = (dp + point) as i64 - ep as i64;
    if ep < len {
        exp += exponent_part(s, p + ep + 1, end)?;
        if !(-22..=22).contains(&exp) {
            return None;
        }
    }
    if mant > 1 << 53 {
        return None;
    }
    Some(exact(mant, exp, neg))
}

/// The common shapes, two words at a time (see the module's docs); None
/// for anything else, which [`general`] then reads.
///
/// The first word holds the integer digits and the point (`-0.000289581096`:
/// `0.000289`); the point is cut out, the byte after the word moved in, so
/// that this word and the next hold the first sixteen significant bytes
/// (`00002895`, `81096,0.`): the digits are then one run, converted a
/// word at a time.
#[inline(always)]
fn words(s: &[u8], at: usize) -> Option<(f64, usize, u8)> {
    let neg = *s.get(at)? == b'-';
    let start = at + usize::from(neg);
    let t0 = word(s, start)? ^ ZEROS;
    // The digits run on through d0 and d1, from `start + skip` on; `point`
    // of them are the integer part.
    let (point, skip, d0) = if t0 & 0xFFFF == u64::from(b'.' ^ b'0') << 8 {
        // `0.` (and `-0.`): the fraction alone, as SI gyro rates and most
        // small readings are printed.
        (0, 2, word(s, start + 2)? ^ ZEROS)
    } else {
        let point = leading(t0);
        if point == 8 || byte(t0, point) != b'.' {
            return integer(s, start, t0, point, neg);
        }
        let below = (1u64 << (8 * point)) - 1;
        let next = u64::from(*s.get(start + 8)? ^ b'0');
        (point, 1, (t0 & below) | ((t0 >> 8) & !below) | (next << 56))
    };
    let n0 = leading(d0);
    let (mant, digits, term) = if n0 < 8 {
        (value(d0, n0), n0, byte(d0, n0))
    } else {
        let d1 = word(s, start + skip + 8)? ^ ZEROS;
        let n1 = leading(d1);
        if n1 == 8 {
            return None; // more than sixteen digits
        }
        (
            swar(d0) * POW10_U64[n1] + value(d1, n1),
            8 + n1,
            byte(d1, n1),
        )
    };
    let i = start + skip + digits;
    if digits == 0 {
        return None; // no digits: not a number, or `nan`, `inf`, `.`
    }
    finish(s, mant, point as i64 - digits as i64, i, term, neg)
}

/// An integer part with no point after it: `t0` the word at `start`,
/// `point` its leading digits (8: too long for this path).
#[inline(always)]
fn integer(s: &[u8], start: usize, t0: u64, point: usize, neg: bool) -> Option<(f64, usize, u8)> {
    if point == 0 || point == 8 {
        return None; // not a number (`nan`, `+1`), or a long integer part
    }
    finish(s, value(t0, point), 0, start + point, byte(t0, point), neg)
}

/// The value of `mant * 10^exp`, its exponent part (if one follows at
/// `s[i]`, which is `term`) applied, where the number ends and the byte there.
#[inline(always)]
fn finish(
    s: &[u8],
    mant: u64,
    mut exp: i64,
    mut i: usize,
    mut term: u8,
    neg: bool,
) -> Option<(f64, usize, u8)> {
    if term | 0x20 == b'e' {
        let sign = s.get(i + 1).copied();
        let j = i + 1 + usize::from(matches!(sign, Some(b'-' | b'+')));
        let t = word(s, j)? ^ ZEROS;
        let n = leading(t);
        if n == 0 || n > 3 {
            return None; // `1e` (the general reader stops before it) or a huge exponent
        }
        let e = value(t, n) as i64;
        exp += if sign == Some(b'-') { -e } else { e };
        if !(-22..=22).contains(&exp) {
            return None; // beyond the exact powers of ten
        }
        i = j + n;
        term = byte(t, n);
    }
    // Without an exponent part, `exp` is within -16..=7 already.
    if mant > 1 << 53 {
        return None;
    }
    Some((exact(mant, exp, neg), i, term))
}

/// Eight ASCII digits at `s[i..i + 8]` as one number, if all eight are digits.
#[inline(always)]
fn eight_digits(s: &[u8], i: usize) -> Option<u64> {
    let word = word(s, i)?;
    let v = word.wrapping_sub(ZEROS);
    // Every byte is a digit when neither b - '0' (below '0') nor b + 0x46
    // (above '9') has its top bit set.
    if (v | word.wrapping_add(0x4646_4646_4646_4646)) & TOPS != 0 {
        return None;
    }
    Some(swar(v))
}

/// Digits one at a time from `s[i..]` into `mant`; the position after them.
#[inline(always)]
fn digit_run(s: &[u8], mut i: usize, mant: &mut u64) -> usize {
    while let Some(&b) = s.get(i) {
        let d = b.wrapping_sub(b'0');
        if d > 9 {
            break;
        }
        *mant = mant.wrapping_mul(10).wrapping_add(u64::from(d));
        i += 1;
    }
    i
}

#[inline(always)]
fn fast_path(s: &[u8], at: usize) -> Option<(f64, usize)> {
    let (neg, start) = match s.get(at) {
        Some(b'-') => (true, at + 1),
        Some(b'+') => (false, at + 1),
        _ => (false, at),
    };
    let mut mant = 0u64;
    // Integer parts are short in logs: one digit at a time; fractions eight at a time.
    let mut i = digit_run(s, start, &mut mant);
    let int_digits = i - start;
    let mut frac_digits = 0;
    if s.get(i) == Some(&b'.') {
        let f = i + 1;
        i = f;
        while let Some(v) = eight_digits(s, i) {
            mant = mant.wrapping_mul(100_000_000).wrapping_add(v);
            i += 8;
        }
        i = digit_run(s, i, &mut mant);
        frac_digits = i - f;
    }
    let total = int_digits + frac_digits;
    if total == 0 || total > 19 {
        return None; // not a number here, or too many digits for a u64
    }
    let mut exp = -(frac_digits as i64);
    if let Some(b'e' | b'E') = s.get(i) {
        let (eneg, mut j) = match s.get(i + 1) {
            Some(b'-') => (true, i + 2),
            Some(b'+') => (false, i + 2),
            _ => (false, i + 1),
        };
        let first = j;
        let mut e = 0i64;
        while let Some(&b) = s.get(j) {
            let d = b.wrapping_sub(b'0');
            if d > 9 || j - first > 4 {
                break;
            }
            e = e * 10 + i64::from(d);
            j += 1;
        }
        if j == first || s.get(j).is_some_and(u8::is_ascii_digit) {
            return None; // `1e` or a huge exponent: the general parser decides
        }
        exp += if eneg { -e } else { e };
        i = j;
    }
    if mant > 1 << 53 || !(-22..=22).contains(&exp) {
        return None;
    }
    Some((exact(mant, exp, neg), i))
}

#[cfg(test)]
mod tests {
    use super::parse_number;

    /// `text` parses to the standard parser's bits, alone (the last bytes
    /// of a piece: digit by digit) and followed by more fields (a word at a
    /// time), ending where it ends.
    fn same(text: &str) {
        let want: f64 = text.parse().unwrap();
        for padded in [text.to_string(), format!("{text},1.5,2.5\n")] {
            let (got, used) = parse_number(padded.as_bytes(), 0).unwrap();
            assert_eq!(used, text.len(), "{padded}");
            assert_eq!(got.to_bits(), want.to_bits(), "{padded}");
        }
    }

    #[test]
    fn short_decimals_equal_the_standard_parser() {
        for text in [
            "0",
            "-0",
            "+7",
            "1.5",
            "-0.000512345678",
            "9.81234567",
            "123456789012345678",
            "0.1",
            "0.30000000000000004",
            "1e22",
            "1e-22",
            "4.5e+3",
            "7.",
            ".25",
            "12345678.87654321",
            "9007199254740993",
            "1e23",
            "1.7976931348623157e308",
            "2.2250738585072011e-308",
            "1234567890123456789012",
            "5e-324",
            // np.savetxt's %.9g, as in a log: each word-path branch.
            "8.72664626e-05",
            "-0.0123456789",
            "-0.000289581096",
            "9999.99",
            "10",
            "0.01",
            "-0.",
            "0.12345678",
            "1234567.1234567",
            "12345678.5",
            "0.1234567890123456",
            "9.81234567e+01",
            "2.5E-3",
        ] {
            same(text);
        }
    }

    #[test]
    fn random_decimals_equal_the_standard_parser() {
        // A fixed sequence of mantissas and exponents, printed the way loggers do.
        let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
        for _ in 0..200_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let v = f64::from_bits((x >> 12) | 0x3FF0_0000_0000_0000) - 1.5;
            let scale = 10f64.powi((x % 17) as i32 - 8);
            let digits = (x >> 5) as usize % 17 + 1;
            same(&format!("{:.*}", digits, v * scale));
            same(&format!("{:.*e}", digits, v * scale));
        }
    }

    #[test]
    fn stops_where_the_number_ends() {
        assert_eq!(parse_number(b"1.25,3", 0), Some((1.25, 4)));
        assert_eq!(parse_number(b"1.25,3", 5), Some((3.0, 6)));
        assert_eq!(parse_number(b"-2e-3\n", 0), Some((-2e-3, 5)));
        assert_eq!(parse_number(b"2e,", 0), Some((2.0, 1)));
        assert!(parse_number(b"x1", 0).is_none());
        assert!(parse_number(b",", 0).is_none());
        assert!(parse_number(b"nan", 0).is_some_and(|(v, n)| v.is_nan() && n == 3));
    }
}
