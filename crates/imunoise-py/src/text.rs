//! `parse_text`: the core's parallel text-table parser on a byte buffer
//! (a memory-mapped file or one block of it).

use crate::to_py;
use imunoise_core::text::{self, Delimiter, Layout};
use numpy::{ndarray::Array2, IntoPyArray, PyArray2, PyReadonlyArray1};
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
