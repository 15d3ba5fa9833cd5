//! One decimal number, fast: Clinger's exact path for the short decimals
//! that loggers print, `fast-float2` for everything else.
//!
//! A number `[+-]digits[.digits][(e|E)[+-]digits]` whose significant
//! digits fit in 19 (so in a `u64`), whose value is at most 2^53 before
//! scaling and whose decimal exponent is within +-22 is `m * 10^e` or
//! `m / 10^-e` with both operands exact in `f64`: one correctly rounded
//! operation, the same `f64` as `strtod` gives. The digits are read eight at
//! a time (SWAR: the eight bytes as one `u64`). Anything else (more
//! digits, large exponents, `nan`, `inf`) goes to `fast-float2`, which is
//! correctly rounded too.

/// Exact powers of ten in `f64`.
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// The number starting at `s[at]` and where it ends, or None if none
/// starts there.
#[inline]
pub(super) fn parse_number(s: &[u8], at: usize) -> Option<(f64, usize)> {
    fast_path(s, at).or_else(|| {
        fast_float2::parse_partial::<f64, _>(&s[at..])
            .ok()
            .map(|(v, used)| (v, at + used))
    })
}

/// Eight ASCII digits at `s[i..i + 8]` as one number, if all eight are digits.
#[inline]
fn eight_digits(s: &[u8], i: usize) -> Option<u64> {
    let bytes: [u8; 8] = s.get(i..i + 8)?.try_into().ok()?;
    let word = u64::from_le_bytes(bytes);
    let v = word.wrapping_sub(0x3030_3030_3030_3030);
    // Every byte is a digit when neither b - '0' (below '0') nor b + 0x46
    // (above '9') has its top bit set.
    if (v | word.wrapping_add(0x4646_4646_4646_4646)) & 0x8080_8080_8080_8080 != 0 {
        return None;
    }
    let v = (v.wrapping_mul(10) + (v >> 8)) & 0x00FF_00FF_00FF_00FF;
    let v = (v.wrapping_mul(100) + (v >> 16)) & 0x0000_FFFF_0000_FFFF;
    Some((v.wrapping_mul(10_000) + (v >> 32)) & 0xFFFF_FFFF)
}

/// Digits one at a time from `s[i..]` into `mant`; the position after them.
#[inline]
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

#[inline]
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
    let m = mant as f64;
    let v = if exp < 0 {
        m / POW10[(-exp) as usize]
    } else {
        m * POW10[exp as usize]
    };
    Some((if neg { -v } else { v }, i))
}

#[cfg(test)]
mod tests {
    use super::parse_number;

    fn same(text: &str) {
        let want: f64 = text.parse().unwrap();
        let (got, used) = parse_number(text.as_bytes(), 0).unwrap();
        assert_eq!(used, text.len(), "{text}");
        assert_eq!(got.to_bits(), want.to_bits(), "{text}");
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
