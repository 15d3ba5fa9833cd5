//! Averaging-factor grids: which `m` (tau = m tau0) to evaluate.

use crate::Error;

/// A named tau grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Grid {
    /// `m = 1, 2, 4, 8, ...` (powers of two).
    Octave,
    /// `m = 1, 2, 4, 10, 20, 40, 100, ...`.
    Decade,
    /// `m = round(10^(k / per_decade))`, duplicates removed: about
    /// `per_decade` points a decade, log-spaced.
    Log {
        /// Points per decade (10 by default).
        per_decade: u32,
    },
    /// Every `m` from 1 up: costs `O(N^2)`; meant for short records.
    All,
}

impl Grid {
    /// Parses `octave`, `decade`, `log`, `all`.
    pub fn from_name(name: &str) -> Result<Grid, Error> {
        match name {
            "octave" => Ok(Grid::Octave),
            "decade" => Ok(Grid::Decade),
            "log" => Ok(Grid::Log { per_decade: 10 }),
            "all" => Ok(Grid::All),
            _ => Err(Error::InvalidParameter(format!(
                "unknown tau grid {name:?}; choose one of octave, decade, log, all, \
                 or give the taus in seconds"
            ))),
        }
    }

    /// Averaging factors `m < n_phase`, increasing, without duplicates.
    /// Factors too large for a particular kind are dropped later
    /// ([`super::Kind::terms`]).
    ///
    /// ```
    /// use imunoise_core::allan::grid::Grid;
    /// assert_eq!(Grid::Octave.factors(1001), vec![1, 2, 4, 8, 16, 32, 64, 128, 256, 512]);
    /// assert_eq!(Grid::Decade.factors(1001), vec![1, 2, 4, 10, 20, 40, 100, 200, 400, 1000]);
    /// assert_eq!(Grid::Log { per_decade: 10 }.factors(12), vec![1, 2, 3, 4, 5, 6, 8, 10]);
    /// ```
    #[must_use]
    pub fn factors(self, n_phase: usize) -> Vec<usize> {
        let mut out = Vec::new();
        match self {
            Grid::Octave => {
                let mut m = 1usize;
                while m < n_phase {
                    out.push(m);
                    m *= 2;
                }
            }
            Grid::Decade => {
                let mut p = 1usize;
                'outer: loop {
                    for k in [1, 2, 4] {
                        if k * p >= n_phase {
                            break 'outer;
                        }
                        out.push(k * p);
                    }
                    p *= 10;
                }
            }
            Grid::Log { per_decade } => {
                let per = f64::from(per_decade.max(1));
                let mut k = 0u32;
                loop {
                    let m = 10f64.powf(f64::from(k) / per).round() as usize;
                    if m >= n_phase {
                        break;
                    }
                    if out.last() != Some(&m) {
                        out.push(m);
                    }
                    k += 1;
                }
            }
            Grid::All => out.extend(1..n_phase),
        }
        out
    }
}
