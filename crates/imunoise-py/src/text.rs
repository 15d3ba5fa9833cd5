//! `read_text` and `parse_text`: the core's parallel text-table parser on
//! a byte buffer (a memory-mapped file, or one block of a stream).

use crate::to_py;
use imunoise_core::text::{self, Delimiter, Layout};
use numpy::{ndarray::Array2, IntoPyArray, PyArray2, PyArrayMethods, PyReadonlyArray1};
use pyo3::prelude::*;

/// Parse the `(columns,)`-field lines of `data` (uint8, 1-D, contiguous),
/// which start line `first_line` of the file. `delimiter` is one byte, or
/// `None` for runs of blanks. Returns `(values, consumed, lines)`: values
/// `(columns, rows)` float64, the bytes parsed (all with `whole`, else up
/// to the last line end) and the lines they held.
#[pyfunction]
#[pyo3(signature = (data, columns, delimiter=None, trailing=false, first_line=1, whole=true))]
pub fn parse_text<'py>(
    py: Python<'py>,
    data: PyReadonlyArray1<'py, u8>,
    columns: usize,
    delimiter: Option<u8>,
    trailing: bool,
    first_line: usize,
    whole: bool,
) -> PyResult<(Bound<'py, PyArray2<f64>>, usize, usize)> {
    let bytes = data.as_slice()?;
    let layout = Layout {
        delimiter: delimiter.map_or(Delimiter::Blanks, Delimiter::Byte),
        columns,
        trailing,
    };
    let out = py
        .detach(|| text::parse(bytes, &layout, first_line, whole))
        .map_err(|e| to_py(&e))?;
    let rows = out.rows;
    let values = Array2::from_shape_vec((columns, rows), out.values)
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    Ok((values.into_pyarray(py), out.consumed, out.lines))
}

/// Parse all of `data` (a memory-mapped file's data lines) like
/// [`parse_text`], into an array numpy allocates (with its huge-page
/// advice: a large table then takes a page fault every 2 MiB, not every
/// 4 KiB). Returns `(out, rows)`: `out` is `(columns, lines)` float64, its
/// first `columns * rows` values the columns, each contiguous.
#[pyfunction]
#[pyo3(signature = (data, columns, delimiter=None, first_line=1))]
pub fn read_text<'py>(
    py: Python<'py>,
    data: PyReadonlyArray1<'py, u8>,
    columns: usize,
    delimiter: Option<u8>,
    first_line: usize,
) -> PyResult<(Bound<'py, PyArray2<f64>>, usize)> {
    let bytes = data.as_slice()?;
    let layout = Layout {
        delimiter: delimiter.map_or(Delimiter::Blanks, Delimiter::Byte),
        columns,
        trailing: false,
    };
    let plan = py.detach(|| text::Plan::new(bytes, true));
    let out = PyArray2::<f64>::zeros(py, [columns, plan.lines], false);
    let rows = {
        let mut rw = out.readwrite();
        let values = rw.as_slice_mut()?;
        py.detach(|| plan.parse_into(bytes, &layout, first_line, values))
            .map_err(|e| to_py(&e))?
    };
    Ok((out, rows))
}
