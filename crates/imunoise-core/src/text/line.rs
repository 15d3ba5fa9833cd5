//! One piece of a text table: its lines, field by field, into the rows of
//! every column.

// Stage 2's loop and its line are forced inline into each build of
// `simd` (as calls they would lose its instruction set and its converter).
#![allow(clippy::inline_always)]

use super::number::{parse_field, parse_number};
use super::simd;
use super::{Delimiter, Layout};
use crate::Error;

/// Fields read as NaN (besides an empty field and what `fast-float2`
/// already reads as a float: `nan`, `inf`, `infinity`, any case).
const NULLS: [&[u8]; 6] = [b"NA", b"N/A", b"null", b"NULL", b"None", b"-nan"];

/// Longest excerpt of a line quoted in an error.
const EXCERPT: usize = 80;

/// The exponent bits of an `f64`: all set in a NaN or an infinity.
const EXPONENT: u64 = 0x7FF0_0000_0000_0000;

/// Text scanned for separators at a time: its positions stay in L1.
const WINDOW: usize = 2 << 10;

/// Where a piece's parse stands.
pub(super) struct Cursor {
    /// Rows written.
    pub(super) row: usize,
    /// The file's line number of the current line.
    pub(super) line: usize,
    /// The OR of every value's exponent bits with all of them set: a bit
    /// on the path of each field, cheaper than a pass over the table after.
    pub(super) nonfinite: u64,
}

/// Parse the lines of `piece` (which starts line `line` of the file) into
/// `cols[j][row]`; the number of rows written (blank lines are skipped) and
/// whether every value is finite (no NaN, no infinity).
pub(super) fn parse_piece(
    piece: &[u8],
    layout: &Layout,
    cols: &mut [&mut [f64]],
    line: usize,
) -> Result<(usize, bool), Error> {
    let mut at = Cursor {
        row: 0,
        line,
        nonfinite: 0,
    };
    let mut pos = 0;
    if let Delimiter::Byte(d) = layout.delimiter {
        if !layout.trailing && d != 0 && d != b'\n' && piece.len() < 1 << 32 {
            pos = simd::parse_indexed(piece, d, layout, cols, &mut at)?;
        }
    }
    while pos < piece.len() {
        pos = one_line(piece, pos, layout, cols, &mut at)?;
    }
    Ok((at.row, at.nonfinite == 0))
}

/// The lines of `piece` whose separators stage 1 ([`super::simd`]: `index`
/// appends the separators of a stretch of text to a buffer) found, window
/// by window, their fields converted by `convert` (the number that is
/// exactly `s[start..end]`, or None); where the lines it leaves start (the
/// last line, when it has no line end). A line that is not `columns`
/// plain numbers takes [`one_line`].
#[inline(always)]
pub(super) fn indexed<I, C>(
    piece: &[u8],
    d: u8,
    layout: &Layout,
    cols: &mut [&mut [f64]],
    at: &mut Cursor,
    index: I,
    convert: C,
) -> Result<usize, Error>
where
    I: Fn(&[u8], usize, usize, &mut [u32], usize) -> usize,
    C: Fn(&[u8], usize, usize) -> Option<f64> + Copy,
{
    let k = cols.len();
    let mut seps = vec![0u32; WINDOW + simd::BLOCK + k];
    let (mut n, mut scanned, mut pos) = (0, 0, 0);
    while scanned < piece.len() {
        let to = (scanned + WINDOW).min(piece.len());
        n = index(piece, scanned, to, &mut seps, n);
        scanned = to;
        // seps[c] is the first separator at or after `pos`, the line start.
        let mut c = skip(&seps[..n], 0, pos);
        while c + k <= n {
            if plain_fields(
                piece,
                pos,
                &seps[c..c + k],
                d,
                cols,
                at.row,
                &mut at.nonfinite,
                convert,
            ) {
                pos = seps[c + k - 1] as usize + 1;
                c += k;
                at.row += 1;
                at.line += 1;
            } else {
                pos = one_line(piece, pos, layout, cols, at)?;
                c = skip(&seps[..n], c, pos);
            }
        }
        // The separators of a line that goes on into the next window.
        seps.copy_within(c..n, 0);
        n -= c;
    }
    Ok(pos)
}

/// The first of `seps[c..]` at or after `pos` (or `seps.len()`).
fn skip(seps: &[u32], mut c: usize, pos: usize) -> usize {
    while c < seps.len() && (seps[c] as usize) < pos {
        c += 1;
    }
    c
}

/// The line at `pos` of plain numbers, whose `k` separators (the last its
/// `\n`) are at `seps`, parsed into row `row`; false if it is anything
/// else (the general path then rewrites the row). Each field starts after
/// the separator before it and ends at the next: the processor need not
/// finish a field to start the next, and the number is converted knowing
/// its length (`convert`).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn plain_fields<C: Fn(&[u8], usize, usize) -> Option<f64>>(
    s: &[u8],
    mut pos: usize,
    seps: &[u32],
    d: u8,
    cols: &mut [&mut [f64]],
    row: usize,
    nonfinite: &mut u64,
    convert: C,
) -> bool {
    let Some((last, rest)) = cols.split_last_mut() else {
        return false;
    };
    for (col, &e) in rest.iter_mut().zip(seps) {
        let e = e as usize;
        if s.get(e) != Some(&d) {
            return false;
        }
        let value = match convert(s, pos, e) {
            Some(v) => v,
            None => match other_field(s, pos, e, false, nonfinite) {
                Some(v) => v,
                None => return false,
            },
        };
        col[row] = value;
        pos = e + 1;
    }
    let Some(&e) = seps.get(rest.len()) else {
        return false;
    };
    let e = e as usize;
    if s.get(e) != Some(&b'\n') {
        return false;
    }
    last[row] = match convert(s, pos, e) {
        Some(v) => v,
        None => match other_field(s, pos, e, true, nonfinite) {
            Some(v) => v,
            None => return false,
        },
    };
    true
}

/// A field of [`plain_fields`] that its `convert` does not take (long,
/// signed with `+`, `inf`, `nan`, before `\r\n`, at the end of a piece):
/// its value if the word path or the general reader reads all of
/// `s[pos..e]` (the last field may end at a `\r` before the line end).
#[cold]
#[inline(never)]
fn other_field(s: &[u8], pos: usize, e: usize, last: bool, nonfinite: &mut u64) -> Option<f64> {
    let (value, end, term, general) = parse_field(s, pos)?;
    if end != e && !(last && end + 1 == e && term == b'\r') {
        return None;
    }
    if general {
        *nonfinite |= u64::from(value.to_bits() & EXPONENT == EXPONENT);
    }
    Some(value)
}

/// One line at `pos`, the general way: the plain path of [`plain_line`]
/// first, else field by field ([`field`]), a blank line skipped; where the
/// next line starts.
fn one_line(
    piece: &[u8],
    mut pos: usize,
    layout: &Layout,
    cols: &mut [&mut [f64]],
    at: &mut Cursor,
) -> Result<usize, Error> {
    let start = pos;
    let (row, line) = (at.row, at.line);
    if let Delimiter::Byte(d) = layout.delimiter {
        if let Some(next) = plain_line(piece, pos, d, layout.trailing, cols, row, &mut at.nonfinite)
        {
            at.row += 1;
            at.line += 1;
            return Ok(next);
        }
    }
    // Anything else: blank lines, empty and null fields, blanks as
    // delimiters, and the lines to refuse.
    let text = skip_blanks(piece, pos);
    at.line += 1;
    if at_line_end(piece, text) {
        return Ok(next_line(piece, text)); // a blank line
    }
    if layout.delimiter == Delimiter::Blanks {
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
        at.nonfinite |= u64::from(value.to_bits() & EXPONENT == EXPONENT);
        pos += used;
    }
    let next =
        line_rest(piece, pos, layout).ok_or_else(|| field_count(piece, start, line, layout))?;
    at.row += 1;
    Ok(next)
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
