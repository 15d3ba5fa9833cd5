//! One piece of a text table: its lines, field by field, into the rows of
//! every column.

use super::number::{parse_field, parse_number};
use super::{Delimiter, Layout};
use crate::Error;

/// Fields read as NaN (besides an empty field and what `fast-float2`
/// already reads as a float: `nan`, `inf`, `infinity`, any case).
const NULLS: [&[u8]; 6] = [b"NA", b"N/A", b"null", b"NULL", b"None", b"-nan"];

/// Longest excerpt of a line quoted in an error.
const EXCERPT: usize = 80;

/// The exponent bits of an `f64`: all set in a NaN or an infinity.
const EXPONENT: u64 = 0x7FF0_0000_0000_0000;

/// Parse the lines of `piece` (which starts line `line` of the file) into
/// `cols[j][row]`; the number of rows written (blank lines are skipped) and
/// whether every value is finite (no NaN, no infinity).
pub(super) fn parse_piece(
    piece: &[u8],
    layout: &Layout,
    cols: &mut [&mut [f64]],
    mut line: usize,
) -> Result<(usize, bool), Error> {
    let mut pos = 0;
    let mut row = 0;
    // The OR of every value's exponent bits with all of them set: a bit on
    // the path of each field, cheaper than a pass over the table after.
    let mut nonfinite = 0;
    let blanks = layout.delimiter == Delimiter::Blanks;
    while pos < piece.len() {
        let start = pos;
        if let Delimiter::Byte(d) = layout.delimiter {
            if let Some(next) =
                plain_line(piece, pos, d, layout.trailing, cols, row, &mut nonfinite)
            {
                pos = next;
                row += 1;
                line += 1;
                continue;
            }
        }
        // Anything else: blank lines, empty and null fields, blanks as
        // delimiters, and the lines to refuse.
        let text = skip_blanks(piece, pos);
        if at_line_end(piece, text) {
            pos = next_line(piece, text); // a blank line
            line += 1;
            continue;
        }
        if blanks {
            pos = text;
        }
        for (j, col) in cols.iter_mut().enumerate() {
            if j > 0 {
                pos = separator(piece, pos, layout.delimiter)
                    .ok_or_else(|| field_count(piece, start, line, layout))?;
            }
            let (value, used) =
                field(piece, pos, layout.delimiter).map_err(|text| Error::NotANumber {
                    line,
                    column: j,
                    field: text,
                })?;
            col[row] = value;
            nonfinite |= u64::from(value.to_bits() & EXPONENT == EXPONENT);
            pos += used;
        }
        pos =
            line_rest(piece, pos, layout).ok_or_else(|| field_count(piece, start, line, layout))?;
        row += 1;
        line += 1;
    }
    Ok((row, nonfinite == 0))
}

/// The common line, numbers separated by `d`, parsed straight through;
/// the start of the next line, or None to take the general path (which
/// rewrites the row).
#[inline]
fn plain_line(
    s: &[u8],
    mut pos: usize,
    d: u8,
    trailing: bool,
    cols: &mut [&mut [f64]],
    row: usize,
    nonfinite: &mut u64,
) -> Option<usize> {
    let last = cols.len() - 1;
    let mut term = 0;
    for (j, col) in cols.iter_mut().enumerate() {
        let (value, end, next, general) = parse_field(s, pos)?;
        col[row] = value;
        if general {
            *nonfinite |= u64::from(value.to_bits() & EXPONENT == EXPONENT);
        }
        pos = end;
        term = next;
        if j < last {
            if term != d {
                return None;
            }
            pos += 1;
        }
    }
    if term == b'\n' && !trailing {
        return Some(pos + 1); // the byte after the number, in hand already
    }
    if trailing && s.get(pos) == Some(&d) {
        pos += 1;
    }
    match s.get(pos) {
        None => Some(pos),
        Some(b'\n') => Some(pos + 1),
        Some(b'\r') if s.get(pos + 1) == Some(&b'\n') => Some(pos + 2),
        _ => None,
    }
}

fn is_blank(b: u8) -> bool {
    b == b' ' || b == b'\t'
}

fn skip_blanks(s: &[u8], mut pos: usize) -> usize {
    while pos < s.len() && is_blank(s[pos]) {
        pos += 1;
    }
    pos
}

/// `pos` is at `\n`, `\r\n` or the end.
fn at_line_end(s: &[u8], pos: usize) -> bool {
    match s.get(pos) {
        None | Some(b'\n') => true,
        Some(b'\r') => matches!(s.get(pos + 1), None | Some(b'\n')),
        _ => false,
    }
}

/// The start of the line after the line end at `pos`.
fn next_line(s: &[u8], pos: usize) -> usize {
    match s.get(pos) {
        Some(b'\r') => (pos + 2).min(s.len()),
        Some(_) => pos + 1,
        None => pos,
    }
}

/// Past the separator at `pos`, or None when the line ends there instead.
fn separator(s: &[u8], pos: usize, delimiter: Delimiter) -> Option<usize> {
    match delimiter {
        Delimiter::Byte(d) => (s.get(pos) == Some(&d)).then_some(pos + 1),
        Delimiter::Blanks => {
            let after = skip_blanks(s, pos);
            (after > pos && !at_line_end(s, after)).then_some(after)
        }
    }
}

/// After the last field: an allowed trailing delimiter or blanks, then the
/// line end; the start of the next line, or None if more fields follow.
fn line_rest(s: &[u8], mut pos: usize, layout: &Layout) -> Option<usize> {
    match layout.delimiter {
        Delimiter::Blanks => pos = skip_blanks(s, pos),
        Delimiter::Byte(d) => {
            if layout.trailing && s.get(pos) == Some(&d) {
                pos += 1;
            }
        }
    }
    at_line_end(s, pos).then(|| next_line(s, pos))
}

/// Ends a field: the delimiter, a line end, or the end of the piece.
fn ends_field(b: Option<&u8>, delimiter: Delimiter) -> bool {
    match (b, delimiter) {
        (None | Some(b'\n' | b'\r'), _) => true,
        (Some(&c), Delimiter::Byte(d)) => c == d,
        (Some(&c), Delimiter::Blanks) => is_blank(c),
    }
}

/// The value of the field at `pos` and the bytes it takes; or the field's
/// text when it is not a number.
fn field(s: &[u8], pos: usize, delimiter: Delimiter) -> Result<(f64, usize), String> {
    if let Some((value, end)) = parse_number(s, pos) {
        if ends_field(s.get(end), delimiter) {
            return Ok((value, end - pos));
        }
    }
    // The slow path: the whole field, blanks around it allowed.
    let mut end = pos;
    while !ends_field(s.get(end), delimiter) {
        end += 1;
    }
    let text = s[pos..end].trim_ascii();
    if text.is_empty() || NULLS.contains(&text) {
        return Ok((f64::NAN, end - pos));
    }
    fast_float2::parse::<f64, _>(text)
        .map(|v| (v, end - pos))
        .map_err(|_| String::from_utf8_lossy(&text[..text.len().min(EXCERPT)]).into_owned())
}

fn field_count(s: &[u8], start: usize, line: usize, layout: &Layout) -> Error {
    let end = memchr::memchr(b'\n', &s[start..]).map_or(s.len(), |i| start + i);
    let text = s[start..end].trim_ascii();
    let found = count_fields(text, layout.delimiter);
    Error::FieldCount {
        line,
        expected: layout.columns,
        found,
        text: String::from_utf8_lossy(&text[..text.len().min(EXCERPT)]).into_owned(),
    }
}

fn count_fields(text: &[u8], delimiter: Delimiter) -> usize {
    match delimiter {
        Delimiter::Byte(d) => memchr::memchr_iter(d, text).count() + 1,
        Delimiter::Blanks => text
            .split(|&b| is_blank(b))
            .filter(|f| !f.is_empty())
            .count(),
    }
}
