//! `parse_text`: the core's parallel text-table parser on a byte buffer (a
//! memory-mapped file, or one block of a stream).

use crate::to_py;
use imunoise_core::text::{self, Delimiter, Layout};
use numpy::{PyArray2, PyArrayMethods, PyReadonlyArray1};
use pyo3::prelude::*;

/// Parse the `(columns,)`-field lines of `data` (uint8, 1-D, contiguous),
/// which start line `first_line` of the file. `delimiter` is one byte, or
/// `None` for runs of blanks. With `whole`, all of `data` is parsed; else
/// only up to its last line end (one block of a stream).
///
/// Returns `(out, rows, consumed, lines, finite)`: `out` is `(columns, lines)`
/// float64, allocated by numpy (with its huge-page advice: a large table
/// then takes a page fault every 2 MiB, not every 4 KiB), its first
/// `columns * rows` values the columns, each contiguous (fewer rows than
/// lines when there are blank lines); the bytes parsed and the lines they
/// held; whether every value is finite (no null, `nan` or `inf` field).
#[pyfunction]
#[allow(clippy::type_complexity)]
#[pyo3(signature = (data, columns, delimiter=None, first_line=1, whole=true))]
pub fn parse_text<'py>(
    py: Python<'py>,
    data: PyReadonlyArray1<'py, u8>,
    columns: usize,
    delimiter: Option<u8>,
    first_line: usize,
    whole: bool,
) -> PyResult<(Bound<'py, PyArray2<f64>>, usize, usize, usize, bool)> {
    let bytes = data.as_slice()?;
    let layout = Layout {
        delimiter: delimiter.map_or(Delimiter::Blanks, Delimiter::Byte),
        columns,
        trailing: false,
    };
    let plan = py.detach(|| text::Plan::new(bytes, whole));
    let out = PyArray2::<f64>::zeros(py, [columns, plan.lines], false);
    let parsed = {
        let mut rw = out.readwrite();
        let values = rw.as_slice_mut()?;
        py.detach(|| plan.parse_into(bytes, &layout, first_line, values))
            .map_err(|e| to_py(&e))?
    };
    Ok((out, parsed.rows, plan.consumed, plan.lines, parsed.finite))
}
