//! The one error type of the core. Each variant carries what the caller needs
//! to say what went wrong, where, and what to do; the Python bindings map
//! each variant onto its own exception class.

/// Everything that can go wrong in the core.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// A sample is NaN or infinite. `index` is the sample's position
    /// (0-based) in the series handed to the kernel.
    #[error(
        "sample {index} is {value}: Allan analysis needs finite samples; \
         drop or interpolate non-finite samples first"
    )]
    NonFinite {
        /// 0-based position of the first non-finite sample.
        index: usize,
        /// The offending value (NaN, inf or -inf).
        value: f64,
    },
    /// The series is too short for the analysis asked of it.
    #[error(
        "{samples} samples are too few: {what} needs at least {needed}; \
         record longer or ask for shorter taus"
    )]
    TooShort {
        /// Samples given.
        samples: usize,
        /// Samples needed.
        needed: usize,
        /// What needed them.
        what: String,
    },
    /// A parameter is outside its domain (a rate <= 0, an averaging factor of
    /// zero, an unknown name). The message says which and what is allowed.
    #[error("{0}")]
    InvalidParameter(String),
    /// A measurement handed to a filter is NaN or infinite. `index` is its
    /// step (0-based row of the measurement series).
    #[error(
        "measurement {index} is {value}: the filters need finite measurements; \
         NaN marks a missing one, which they predict through when asked to skip \
         missing measurements (skip_missing=True); replace or drop infinite values"
    )]
    NonFiniteMeasurement {
        /// 0-based step of the first non-finite measurement.
        index: usize,
        /// The offending value (NaN, inf or -inf).
        value: f64,
    },
    /// An array (a model matrix, the measurements) has the wrong shape. The
    /// message names the array, its shape and the one needed.
    #[error("{0}")]
    Shape(String),
    /// A covariance that must be positive definite (or semi-definite) is not:
    /// a model's `Q`, `R`, `P0`, or an innovation covariance that lost
    /// definiteness while filtering. The message says which and what to do.
    #[error("{0}")]
    NotPositiveDefinite(String),
    /// A field of a text table is not a number. `line` is 1-based in the
    /// file, `column` 0-based; `field` is the text found.
    #[error("line {line}, column {column}: {field:?} is not a number")]
    NotANumber {
        /// 1-based line of the file.
        line: usize,
        /// 0-based field of the line.
        column: usize,
        /// The field's text (at most 80 bytes).
        field: String,
    },
    /// A line of a text table has more or fewer fields than the table.
    #[error("line {line} has {found} fields, not {expected}: {text:?}")]
    FieldCount {
        /// 1-based line of the file.
        line: usize,
        /// Fields of the table.
        expected: usize,
        /// Fields on the line.
        found: usize,
        /// The line (at most 80 bytes).
        text: String,
    },
    /// An error in one channel of multi-channel data.
    #[error("channel {channel}: {source}")]
    InChannel {
        /// 0-based channel (column) index.
        channel: usize,
        /// What went wrong there.
        source: Box<Error>,
    },
}
