//! Delimited text of numbers (CSV, TSV, whitespace-separated logs), parsed
//! in parallel into columns of `f64`.
//!
//! An IMU log in text is a long table of decimal numbers, one sample a
//! line. [`parse`] takes the bytes after the header (a memory-mapped file
//! or one block of it), cuts them into pieces at line ends, counts the
//! lines of every piece, gives each piece its rows of every column, and
//! parses the pieces on all cores. Every number is correctly rounded
//! (the `fast-float2` crate: the same `f64` as `strtod`); an empty field or
//! a null token (`nan`, `NA`, `N/A`, `null`, `None`, ...) becomes NaN;
//! anything else is an [`Error::NotANumber`] naming its line and column,
//! and a line with too few or too many fields an [`Error::FieldCount`].
//! Blank lines are skipped; `\r\n` line ends are accepted. The parse also
//! says whether every value is finite ([`Parsed::finite`]), so that a
//! caller need not make another pass over the table to find out.
//!
//! A piece with a one-byte delimiter is parsed in two stages, window by
//! window (2 KiB of text): stage 1 (`simd`) finds every delimiter and line
//! end, 64 bytes per mask (AVX2 when the processor has it); stage 2
//! (`line`) converts each field knowing where it ends, so that the
//! processor need not finish one field to start the next. A field it does
//! not take (a long number, `+`, `inf`, the last before `\r\n`) goes to the
//! word-at-a-time reader; a line that is not all numbers (a null, blanks,
//! a wrong field count) takes the general path, field by field, as before.
//!
//! Quoting is not handled here: a file with quoted fields goes to a general
//! CSV reader. The layout (delimiter, number of columns, where the data
//! start) is found by the caller from the file's first lines.
//!
//! ```
//! use imunoise_core::text::{parse, Delimiter, Layout};
//!
//! let layout = Layout { delimiter: Delimiter::Byte(b','), columns: 2, trailing: false };
//! let out = parse(b"0,1.5\n0.01,nan\n\n0.02,-2e-3\n", &layout, 2, true).unwrap();
//! assert_eq!(out.rows, 3);
//! assert_eq!(out.column(0), &[0.0, 0.01, 0.02]);
//! assert!(out.column(1)[1].is_nan() && out.column(1)[2] == -2e-3);
//! ```

mod line;
mod number;
mod simd;

use crate::Error;
use rayon::prelude::*;

/// What separates the fields of a line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Delimiter {
    /// One byte: `,`, `\t`, `;`.
    Byte(u8),
    /// Runs of blanks (spaces and tabs); blanks at the start and end of a
    /// line are ignored.
    Blanks,
}

/// The shape of the table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// The field separator.
    pub delimiter: Delimiter,
    /// Fields on every line.
    pub columns: usize,
    /// Every line may end with one extra delimiter (`1,2,3,`).
    pub trailing: bool,
}

/// Columns parsed from a run of lines.
#[derive(Debug, Clone, PartialEq)]
pub struct Parsed {
    /// Data rows (blank lines are not rows).
    pub rows: usize,
    /// Column-major values: column `j` is `values[j * rows..(j + 1) * rows]`.
    pub values: Vec<f64>,
    /// Bytes of the input parsed (all of it, or up to its last line end).
    pub consumed: usize,
    /// Lines parsed, blank lines included (the line number of the next
    /// block is `first_line + lines`).
    pub lines: usize,
    /// Every value is finite: no field was a null, `nan` or `inf`.
    pub finite: bool,
}

/// What [`Plan::parse_into`] wrote.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rows {
    /// Data rows (blank lines are not rows).
    pub rows: usize,
    /// Every value is finite (no NaN, no infinity): a caller need not look.
    pub finite: bool,
}

impl Parsed {
    /// Column `j`, `(rows,)`.
    #[must_use]
    pub fn column(&self, j: usize) -> &[f64] {
        &self.values[j * self.rows..(j + 1) * self.rows]
    }
}

/// Smallest piece a thread is given, bytes.
const MIN_PIECE: usize = 1 << 20;

/// Parse `data`, whose first byte starts line `first_line` (1-based) of the
/// file.
///
/// With `whole`, all of `data` is parsed (its last line may lack a line
/// end). Without it, `data` is one block of a longer stream: only the
/// lines up to its last `\n` are parsed, and [`Parsed::consumed`] says where
/// the next block starts.
pub fn parse(
    data: &[u8],
    layout: &Layout,
    first_line: usize,
    whole: bool,
) -> Result<Parsed, Error> {
    let plan = Plan::new(data, whole);
    // Zeroed memory comes from the system lazily: no pass to clear it.
    let mut values = vec![0.0; layout.columns * plan.lines];
    let Rows { rows, finite } = plan.parse_into(data, layout, first_line, &mut values)?;
    values.truncate(layout.columns * rows);
    Ok(Parsed {
        rows,
        values,
        consumed: plan.consumed,
        lines: plan.lines,
        finite,
    })
}

/// Where the pieces of a text are and how many lines each holds: the first
/// half of [`parse`], so that a caller can allocate the output itself
/// (`columns * lines` values; numpy's allocator asks for huge pages, which
/// saves a page fault every 4 KiB of a large table).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Plan {
    bounds: Vec<usize>,
    counts: Vec<usize>,
    /// Lines of the text, blank lines included: the most rows it can give.
    pub lines: usize,
    /// Bytes the plan covers (all, or up to the last line end).
    pub consumed: usize,
}

impl Plan {
    /// The plan of `data`: all of it with `whole`, else up to its last `\n`.
    #[must_use]
    pub fn new(data: &[u8], whole: bool) -> Plan {
        let end = if whole {
            data.len()
        } else {
            memchr::memrchr(b'\n', data).map_or(0, |i| i + 1)
        };
        let bounds = piece_bounds(&data[..end], rayon::current_num_threads());
        let counts: Vec<usize> = bounds
            .par_windows(2)
            .map(|w| count_lines(&data[w[0]..w[1]]))
            .collect();
        Plan {
            lines: counts.iter().sum(),
            bounds,
            counts,
            consumed: end,
        }
    }

    /// Parse the planned text of `data` into `out` (`columns * lines`
    /// values: column `j` at `out[j * lines..]`); the rows parsed, and
    /// whether all values are finite. Blank lines leave fewer rows than
    /// lines: then the columns are moved up to be contiguous, column `j` at
    /// `out[j * rows..(j + 1) * rows]`.
    pub fn parse_into(
        &self,
        data: &[u8],
        layout: &Layout,
        first_line: usize,
        out: &mut [f64],
    ) -> Result<Rows, Error> {
        let k = layout.columns;
        if k == 0 {
            return Err(Error::InvalidParameter(
                "a text table needs at least one column".into(),
            ));
        }
        if out.len() != k * self.lines || data.len() < self.consumed {
            return Err(Error::Shape(format!(
                "the output holds {} values, the plan needs {} ({k} columns of {} lines), \
                 and the text {} bytes of {}",
                out.len(),
                k * self.lines,
                self.lines,
                data.len(),
                self.consumed
            )));
        }
        let pieces: Vec<&[u8]> = self.bounds.windows(2).map(|w| &data[w[0]..w[1]]).collect();
        let mut slots: Vec<Vec<&mut [f64]>> =
            (0..pieces.len()).map(|_| Vec::with_capacity(k)).collect();
        if self.lines > 0 {
            for column in out.chunks_mut(self.lines) {
                let mut rest = column;
                for (slot, &c) in slots.iter_mut().zip(&self.counts) {
                    let (head, tail) = rest.split_at_mut(c);
                    slot.push(head);
                    rest = tail;
                }
            }
        }
        let mut starts = Vec::with_capacity(pieces.len());
        let mut line = first_line;
        for &c in &self.counts {
            starts.push(line);
            line += c;
        }
        let rows: Vec<Result<(usize, bool), Error>> = pieces
            .par_iter()
            .zip(slots.into_par_iter())
            .zip(starts.par_iter())
            .map(|((piece, mut cols), &start)| line::parse_piece(piece, layout, &mut cols, start))
            .collect();
        let mut per_piece = Vec::with_capacity(rows.len());
        let mut finite = true;
        for r in rows {
            let (n, f) = r?; // the first error in file order
            per_piece.push(n);
            finite &= f;
        }
        let total: usize = per_piece.iter().sum();
        if total < self.lines {
            compact(out, self.lines, &self.counts, &per_piece);
        }
        Ok(Rows {
            rows: total,
            finite,
        })
    }
}

/// Close the gaps that blank lines left: rows of piece `p` sit at
/// `offset(counts, p)` in columns of stride `stride`; afterwards the columns
/// are contiguous, of length `sum(rows)`.
fn compact(values: &mut [f64], stride: usize, counts: &[usize], rows: &[usize]) {
    let total: usize = rows.iter().sum();
    let k = values.len() / stride.max(1);
    let mut dst = 0;
    for j in 0..k {
        let mut src = j * stride;
        for (&c, &r) in counts.iter().zip(rows) {
            values.copy_within(src..src + r, dst);
            dst += r;
            src += c;
        }
        debug_assert_eq!(dst, (j + 1) * total);
    }
}

/// Lines in `piece`: its line ends, plus one for a last line without one.
fn count_lines(piece: &[u8]) -> usize {
    let ends = memchr::memchr_iter(b'\n', piece).count();
    ends + usize::from(piece.last().is_some_and(|&b| b != b'\n'))
}

/// Piece boundaries: about `16 * threads` pieces of at least [`MIN_PIECE`]
/// bytes, each ending just after a line end (the last at the end of
/// `data`). Small pieces keep every core busy to the end: a core held up
/// by another process leaves at most one small piece for the others to
/// wait on.
fn piece_bounds(data: &[u8], threads: usize) -> Vec<usize> {
    let n = (data.len() / MIN_PIECE).clamp(1, 16 * threads.max(1));
    let mut bounds = vec![0];
    for i in 1..n {
        let nominal = (data.len() * i / n).max(*bounds.last().unwrap_or(&0));
        match memchr::memchr(b'\n', &data[nominal..]) {
            Some(at) if nominal + at + 1 < data.len() => bounds.push(nominal + at + 1),
            _ => break,
        }
    }
    bounds.push(data.len());
    bounds.dedup();
    bounds
}

#[cfg(test)]
mod tests;
