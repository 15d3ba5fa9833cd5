//! Exact parses of small tables, every refusal, and block-wise parsing
//! equal to the whole.

use super::{parse, Delimiter, Layout, Parsed};
use crate::Error;
use std::fmt::Write;

fn csv(columns: usize) -> Layout {
    Layout {
        delimiter: Delimiter::Byte(b','),
        columns,
        trailing: false,
    }
}

fn blanks(columns: usize) -> Layout {
    Layout {
        delimiter: Delimiter::Blanks,
        columns,
        trailing: false,
    }
}

#[test]
fn numbers_in_every_spelling() {
    let out = parse(b"1,+2.5,-3e2,.5,7.,1E-3\n", &csv(6), 1, true).unwrap();
    assert_eq!(out.rows, 1);
    let row: Vec<f64> = (0..6).map(|j| out.column(j)[0]).collect();
    assert_eq!(row, [1.0, 2.5, -300.0, 0.5, 7.0, 1e-3]);
}

#[test]
fn correctly_rounded_like_strtod() {
    // Halfway and long-mantissa cases that a naive parser gets wrong.
    let text =
        "0.1,2.2250738585072011e-308,9007199254740993,1.7976931348623157e308,0.30000000000000004\n";
    let out = parse(text.as_bytes(), &csv(5), 1, true).unwrap();
    let want: Vec<f64> = text.trim().split(',').map(|f| f.parse().unwrap()).collect();
    let got: Vec<f64> = (0..5).map(|j| out.column(j)[0]).collect();
    assert_eq!(got, want);
}

#[test]
fn nulls_are_nan_and_blank_lines_skipped() {
    let text = b"1,nan\n\n2,\r\n3,NA\n  \n4,N/A\n5,null\n6,None\n7,-nan\n8,NAN\n9, 4.5 \n";
    let out = parse(text, &csv(2), 1, true).unwrap();
    assert_eq!(out.rows, 9);
    assert_eq!(out.lines, 11);
    assert!(!out.finite);
    assert_eq!(
        out.column(0),
        &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]
    );
    assert!(out.column(1)[..8].iter().all(|v| v.is_nan()));
    assert_eq!(out.column(1)[8], 4.5);
}

#[test]
fn whitespace_tables_and_trailing_delimiters() {
    let out = parse(b"  1\t 2   3 \n4 5 6\r\n7 8 9", &blanks(3), 1, true).unwrap();
    assert_eq!(out.rows, 3);
    assert_eq!(out.column(2), &[3.0, 6.0, 9.0]);
    let layout = Layout {
        trailing: true,
        ..csv(2)
    };
    let out = parse(b"1,2,\n3,4,\n", &layout, 1, true).unwrap();
    assert_eq!(out.column(1), &[2.0, 4.0]);
}

#[test]
fn text_is_refused_with_its_line_and_column() {
    let err = parse(b"1,2\n3,4\n5,oops\n", &csv(2), 10, true).unwrap_err();
    assert_eq!(
        err,
        Error::NotANumber {
            line: 12,
            column: 1,
            field: "oops".into()
        }
    );
    let err = parse(b"1,2\n3,2.5x\n", &csv(2), 1, true).unwrap_err();
    assert!(matches!(
        err,
        Error::NotANumber {
            line: 2,
            column: 1,
            ..
        }
    ));
}

#[test]
fn wrong_field_counts_are_refused() {
    let err = parse(b"1,2,3\n4,5\n", &csv(3), 1, true).unwrap_err();
    assert_eq!(
        err,
        Error::FieldCount {
            line: 2,
            expected: 3,
            found: 2,
            text: "4,5".into()
        }
    );
    let err = parse(b"1 2\n3 4 5\n", &blanks(2), 1, true).unwrap_err();
    assert!(matches!(
        err,
        Error::FieldCount {
            line: 2,
            found: 3,
            ..
        }
    ));
    assert!(parse(b"1,2\n", &csv(0), 1, true).is_err());
}

fn table(rows: usize, blank_every: usize) -> (String, Vec<Vec<f64>>) {
    let mut text = String::new();
    let mut cols = vec![Vec::new(); 3];
    let mut x = 0.123_456_789_f64;
    for i in 0..rows {
        if blank_every > 0 && i % blank_every == 0 {
            text.push('\n');
        }
        x = (x * 3.9 * (1.0 - x)).abs(); // a chaotic sequence: every digit used
        let row = [i as f64 / 100.0, x - 0.5, 9.81 + x * 1e-3];
        writeln!(text, "{:.9e},{},{:.6}", row[0], row[1], row[2]).unwrap();
        for (c, v) in cols.iter_mut().zip(row) {
            c.push(v);
        }
    }
    (text, cols)
}

fn check(out: &Parsed, text: &str) {
    let want: Vec<Vec<f64>> = (0..3)
        .map(|j| {
            text.lines()
                .filter(|l| !l.is_empty())
                .map(|l| l.split(',').nth(j).unwrap().parse().unwrap())
                .collect()
        })
        .collect();
    for (j, w) in want.iter().enumerate() {
        assert_eq!(out.column(j), w.as_slice(), "column {j}");
    }
}

#[test]
fn many_pieces_equal_the_text_with_blank_lines_anywhere() {
    // Over 4 MB, so several pieces are parsed in parallel.
    let (text, cols) = table(150_000, 997);
    assert!(text.len() > 4 << 20);
    let out = parse(text.as_bytes(), &csv(3), 1, true).unwrap();
    assert_eq!(out.rows, cols[0].len());
    check(&out, &text);
}

#[test]
fn blocks_parse_to_the_same_columns_as_the_whole() {
    let (text, _) = table(5_000, 0);
    let data = text.as_bytes();
    let whole = parse(data, &csv(3), 1, true).unwrap();
    let mut cols = vec![Vec::new(); 3];
    let (mut pos, mut line) = (0, 1);
    while pos < data.len() {
        let block = &data[pos..(pos + 4099).min(data.len())];
        let last = pos + block.len() == data.len();
        let part = parse(block, &csv(3), line, last).unwrap();
        for (j, c) in cols.iter_mut().enumerate() {
            c.extend_from_slice(part.column(j));
        }
        pos += part.consumed;
        line += part.lines;
    }
    for (j, c) in cols.iter().enumerate() {
        assert_eq!(c.as_slice(), whole.column(j));
    }
    let err = parse(b"1,2\n3,4\n5,x", &csv(2), 1, false).unwrap();
    assert_eq!((err.rows, err.consumed, err.lines), (2, 8, 2));
}

#[test]
fn an_error_past_the_first_piece_names_its_own_line() {
    let (mut text, cols) = table(150_000, 0);
    text.push_str("1,2,zz\n");
    let err = parse(text.as_bytes(), &csv(3), 2, true).unwrap_err();
    assert_eq!(
        err,
        Error::NotANumber {
            line: cols[0].len() + 2,
            column: 2,
            field: "zz".into()
        }
    );
}

#[test]
fn the_parse_says_whether_every_value_is_finite() {
    // The fast path's numbers, the general path's, then one non-finite
    // value anywhere (fast path: `inf`; general path: a null) in a later piece.
    let (text, _) = table(100_000, 0);
    assert!(parse(text.as_bytes(), &csv(3), 1, true).unwrap().finite);
    assert!(
        parse(b"1,+2,3\n4, 5 ,6\n", &csv(3), 1, true)
            .unwrap()
            .finite
    );
    for bad in ["inf", "-Infinity", "nan", "NA", " null ", ""] {
        let t = format!("{text}1.5,{bad},2.5\n");
        let out = parse(t.as_bytes(), &csv(3), 1, true).unwrap();
        assert_eq!(out.rows, 100_001);
        assert!(!out.finite, "{bad:?}");
    }
}

#[test]
fn empty_input_has_no_rows() {
    let out = parse(b"", &csv(2), 1, true).unwrap();
    assert_eq!((out.rows, out.lines, out.values.len()), (0, 0, 0));
}

#[test]
fn a_plan_parses_into_the_callers_buffer() {
    let data = b"1,2\n\n3,4\n5,6";
    let plan = super::Plan::new(data, true);
    assert_eq!((plan.lines, plan.consumed), (4, data.len()));
    let mut out = vec![f64::NAN; 2 * plan.lines];
    let rows = plan.parse_into(data, &csv(2), 1, &mut out).unwrap();
    assert_eq!((rows.rows, rows.finite), (3, true));
    assert_eq!(&out[..6], &[1.0, 3.0, 5.0, 2.0, 4.0, 6.0]);
    let mut short = vec![0.0; 3];
    assert!(matches!(
        plan.parse_into(data, &csv(2), 1, &mut short),
        Err(Error::Shape(_))
    ));
}

/// A random field as loggers and tools print numbers: C's `%.9g`,
/// `%.17g` and `%e` shapes, fixed decimals, integers (some with `+`),
/// long mantissas, tiny and huge exponents, and now and then `nan`,
/// `inf` or `-Infinity`. `x` is the state of a xorshift generator.
pub(super) fn random_field(x: &mut u64) -> String {
    let mut next = || {
        *x ^= *x << 13;
        *x ^= *x >> 7;
        *x ^= *x << 17;
        *x
    };
    let r = next();
    let unit = f64::from_bits((next() >> 12) | 0x3FF0_0000_0000_0000) - 1.0;
    let sign = if r & 1 == 0 { -1.0 } else { 1.0 };
    let power = (r >> 8) % 40;
    let v = sign * unit * 10f64.powi(power as i32 - 20);
    // C's exponent: a sign and at least two digits.
    let c_exp = |text: String| -> String {
        let (m, e) = text.split_once('e').unwrap_or((&text, "0"));
        let e: i32 = e.parse().unwrap_or(0);
        format!("{m}e{}{:02}", if e < 0 { '-' } else { '+' }, e.abs())
    };
    let g = |digits: usize| -> String {
        // C's %.{digits}g: exponent form outside 1e-5..1e{digits}, no trailing zeros.
        let e = if v == 0.0 {
            0
        } else {
            v.abs().log10().floor() as i32
        };
        if e < -4 || e >= digits as i32 {
            let t = format!("{:.*e}", digits - 1, v);
            let (m, ex) = t.split_once('e').unwrap_or((&t, "0"));
            let m = if m.contains('.') {
                m.trim_end_matches('0').trim_end_matches('.')
            } else {
                m
            };
            c_exp(format!("{m}e{ex}"))
        } else {
            let t = format!("{:.*}", (digits as i32 - 1 - e).max(0) as usize, v);
            if t.contains('.') {
                t.trim_end_matches('0').trim_end_matches('.').to_string()
            } else {
                t
            }
        }
    };
    match (r >> 16) % 12 {
        0..=3 => g(9),
        4 => g(17),
        5 => c_exp(format!("{:.*e}", (r >> 24) as usize % 10, v)),
        6 => format!("{:.*}", (r >> 24) as usize % 18, v),
        7 => {
            let magnitude = next() >> ((r >> 26) % 64);
            let sign = if sign < 0.0 {
                "-"
            } else if r & 2 == 0 {
                "+"
            } else {
                ""
            };
            format!("{sign}{magnitude}")
        }
        8 => format!("{v}"),
        9 => {
            // A long mantissa: up to 30 digits, a point anywhere.
            let digits: String = (0..=(r >> 24) % 30)
                .map(|i| char::from(b'0' + ((next() >> i) % 10) as u8))
                .collect();
            let at = (r >> 40) as usize % (digits.len() + 1);
            format!(
                "{}{}.{}",
                if sign < 0.0 { "-" } else { "" },
                &digits[..at],
                &digits[at..]
            )
        }
        10 => {
            // Any exponent, written with 1 to 3 digits, `E` or `e`, signed or not.
            let mark = if r & 8 == 0 { 'e' } else { 'E' };
            let esign = ["-", "+", ""][(r >> 4) as usize % 3];
            format!(
                "{:.*}{mark}{esign}{}",
                (r >> 24) as usize % 9,
                sign * unit * 10.0,
                (r >> 32) % 330
            )
        }
        _ => [
            "nan",
            "inf",
            "-inf",
            "NaN",
            "-Infinity",
            "1e400",
            "-1e-400",
            "0",
            "-0",
            "-0.0",
        ][(r >> 24) as usize % 10]
            .to_string(),
    }
}

/// Rust's own parse (correctly rounded, as strtod and Python's `float()`).
fn strtod(field: &str) -> f64 {
    field.parse().unwrap_or_else(|_| panic!("{field:?}"))
}

#[test]
fn random_fields_of_every_shape_parse_to_strtods_bits() {
    // Over 2 MiB, so many pieces, windows and lines across their edges; the
    // last line has no line end and short fields near the end of the text.
    let mut x = 0x2545_F491_4F6C_DD1D;
    let (k, rows) = (7, 40_000);
    let mut text = String::new();
    let mut want = vec![Vec::new(); k];
    for _ in 0..rows {
        let fields: Vec<String> = (0..k).map(|_| random_field(&mut x)).collect();
        text.push_str(&fields.join(","));
        text.push('\n');
        for (w, f) in want.iter_mut().zip(&fields) {
            w.push(strtod(f));
        }
    }
    text.push_str("1,2,3,4,5,-6,7e-3");
    for (w, v) in want.iter_mut().zip([1.0, 2.0, 3.0, 4.0, 5.0, -6.0, 7e-3]) {
        w.push(v);
    }
    assert!(text.len() > 2 << 20);
    let out = parse(text.as_bytes(), &csv(k), 1, true).unwrap();
    assert_eq!(out.rows, rows + 1);
    assert!(!out.finite);
    for (j, w) in want.iter().enumerate() {
        let got: Vec<u64> = out.column(j).iter().map(|v| v.to_bits()).collect();
        let w: Vec<u64> = w.iter().map(|v| v.to_bits()).collect();
        assert_eq!(got, w, "column {j}");
    }
}

#[test]
fn crlf_blank_lines_and_odd_fields_among_plain_lines() {
    // The fast path's lines broken now and then by every line the general
    // path takes: `\r\n`, blank lines, spaces, nulls, `+`, too long numbers.
    let odd = [
        "1,2,3\r\n",
        "\n",
        " 4, 5 ,6\n",
        "NA,,8\n",
        "+1,+2.5,-3\n",
        "1.2345678901234567890,2,3\n",
        "\r\n",
    ];
    let mut text = String::new();
    let mut want: Vec<[f64; 3]> = Vec::new();
    let mut x = 0x9E37_79B9_7F4A_7C15u64;
    for i in 0..60_000 {
        if i % 97 == 0 {
            let line = odd[(i / 97) % odd.len()];
            text.push_str(line);
            let fields: Vec<&str> = line.trim_end().split(',').map(str::trim).collect();
            if fields.len() == 3 {
                let v = |f: &str| {
                    if f.is_empty() || f == "NA" {
                        f64::NAN
                    } else {
                        strtod(f)
                    }
                };
                want.push([v(fields[0]), v(fields[1]), v(fields[2])]);
            }
            continue;
        }
        let f: Vec<String> = (0..3).map(|_| random_field(&mut x)).collect();
        text.push_str(&f.join(","));
        text.push_str(if i % 5 == 0 { "\r\n" } else { "\n" });
        want.push([strtod(&f[0]), strtod(&f[1]), strtod(&f[2])]);
    }
    let out = parse(text.as_bytes(), &csv(3), 1, true).unwrap();
    assert_eq!(out.rows, want.len());
    for j in 0..3 {
        for (r, w) in want.iter().enumerate() {
            assert_eq!(
                out.column(j)[r].to_bits(),
                w[j].to_bits(),
                "row {r} column {j}"
            );
        }
    }
}
