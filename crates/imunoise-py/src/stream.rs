//! `AllanStream`: the two-pass streaming Allan accumulator of the core.

use imunoise_core::allan::stream::{MultiScan, MultiSweep};
use imunoise_core::allan::Kind;
use numpy::PyReadonlyArray2;
use pyo3::prelude::*;

use crate::{columns_tuple, errors, to_py};

/// The two passes of `imunoise_core::allan::stream` over `(rows, channels)`
/// float64 chunks: `scan` every chunk, `start` the sweep, `sweep` every
/// chunk again, `finish`.
#[pyclass(module = "imunoise._core")]
pub struct AllanStream {
    scan: Option<MultiScan>,
    sweep: Option<MultiSweep>,
}

#[pymethods]
impl AllanStream {
    #[new]
    fn new() -> Self {
        AllanStream {
            scan: Some(MultiScan::default()),
            sweep: None,
        }
    }

    /// Pass 1: add a chunk.
    #[allow(clippy::needless_pass_by_value)]
    fn scan(&mut self, py: Python<'_>, chunk: PyReadonlyArray2<'_, f64>) -> PyResult<()> {
        let scan = self
            .scan
            .as_mut()
            .ok_or_else(|| errors::InvalidParameterError::new_err("pass 1 is over"))?;
        let view = chunk.as_array();
        py.detach(|| scan.push(view)).map_err(|e| to_py(&e))
    }

    /// Samples a channel seen by pass 1.
    fn samples(&self) -> usize {
        self.scan.as_ref().map_or(0, MultiScan::len)
    }

    /// End pass 1 and start pass 2 for `kind` at `factors`.
    fn start(&mut self, kind: &str, factors: Vec<usize>, max_window: usize) -> PyResult<()> {
        let kind = Kind::from_name(kind).map_err(|e| to_py(&e))?;
        let scan = self
            .scan
            .take()
            .ok_or_else(|| errors::InvalidParameterError::new_err("pass 2 already started"))?;
        self.sweep = Some(
            scan.sweep(kind, &factors, max_window)
                .map_err(|e| to_py(&e))?,
        );
        Ok(())
    }

    /// Pass 2: add a chunk.
    #[allow(clippy::needless_pass_by_value)]
    fn sweep(&mut self, py: Python<'_>, chunk: PyReadonlyArray2<'_, f64>) -> PyResult<()> {
        let sweep = self
            .sweep
            .as_mut()
            .ok_or_else(|| errors::InvalidParameterError::new_err("call start() first"))?;
        let view = chunk.as_array();
        py.detach(|| sweep.push(view)).map_err(|e| to_py(&e))
    }

    /// The result, one tuple of arrays per channel as `allan()` returns.
    #[pyo3(signature = (rate, alpha=None, edf=true))]
    fn finish<'py>(
        &mut self,
        py: Python<'py>,
        rate: f64,
        alpha: Option<i32>,
        edf: bool,
    ) -> PyResult<Vec<Bound<'py, pyo3::types::PyTuple>>> {
        let sweep = self
            .sweep
            .take()
            .ok_or_else(|| errors::InvalidParameterError::new_err("call start() first"))?;
        let result = py
            .detach(|| sweep.finish(rate, alpha, edf))
            .map_err(|e| to_py(&e))?;
        result.iter().map(|pts| columns_tuple(py, pts)).collect()
    }
}
