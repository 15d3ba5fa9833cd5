//! The members of the Allan family and what each needs of the data.

use crate::Error;

/// Which variance of the Allan family to compute.
///
/// Each is a sum of squared finite differences of the phase `x` (the
/// integrated rate, `x_i = tau0 * sum_{j<i} y_j`), with `tau = m * tau0`:
///
/// | kind | estimator (phase form) | difference order `d` | terms `n` (phase length `N`) |
/// |---|---|---|---|
/// | `Standard` | `sum (x_{i+2m} - 2x_{i+m} + x_i)^2 / (2 tau^2 n)`, i = 0, m, 2m, ... | 2 | `floor((N-1)/m) - 1` |
/// | `Overlapping` | the same over every `i` | 2 | `N - 2m` |
/// | `Modified` | `sum_j (sum_{i=j}^{j+m-1} (x_{i+2m} - 2x_{i+m} + x_i))^2 / (2 m^2 tau^2 n)` | 2 | `N - 3m + 1` |
/// | `Time` | `tau^2 / 3 * Modified` (TVAR; its root TDEV is in phase units) | 2 | `N - 3m + 1` |
/// | `Hadamard` | `sum (x_{i+3m} - 3x_{i+2m} + 3x_{i+m} - x_i)^2 / (6 tau^2 n)`, i = 0, m, ... | 3 | `floor((N-1)/m) - 2` |
/// | `OverlappingHadamard` | the same over every `i` | 3 | `N - 3m` |
/// | `Total` | overlapping form over the series extended by reflection at both ends | 2 | `N - 2` |
///
/// (NIST SP 1065, sections 5.2.2 to 5.2.11.) The counts are the ones
/// allantools reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Kind {
    /// Non-overlapping Allan variance.
    Standard,
    /// Overlapping Allan variance (the usual choice for IMU analysis).
    Overlapping,
    /// Modified Allan variance.
    Modified,
    /// Time variance (TVAR), `tau^2/3` times the modified Allan variance.
    Time,
    /// Non-overlapping Hadamard variance (insensitive to a linear rate drift).
    Hadamard,
    /// Overlapping Hadamard variance.
    OverlappingHadamard,
    /// Total variance (reflected extension; better confidence at long tau).
    Total,
}

impl Kind {
    /// All kinds with their names, in the order documented.
    pub const ALL: [(Kind, &'static str); 7] = [
        (Kind::Standard, "standard"),
        (Kind::Overlapping, "overlapping"),
        (Kind::Modified, "modified"),
        (Kind::Time, "time"),
        (Kind::Hadamard, "hadamard"),
        (Kind::OverlappingHadamard, "overlapping_hadamard"),
        (Kind::Total, "total"),
    ];

    /// Parses a kind from its name (see [`Kind::ALL`]).
    pub fn from_name(name: &str) -> Result<Kind, Error> {
        Kind::ALL
            .iter()
            .find(|(_, n)| *n == name)
            .map(|(k, _)| *k)
            .ok_or_else(|| {
                let names: Vec<&str> = Kind::ALL.iter().map(|(_, n)| *n).collect();
                Error::InvalidParameter(format!(
                    "unknown Allan kind {name:?}; choose one of {}",
                    names.join(", ")
                ))
            })
    }

    /// The name of this kind.
    #[must_use]
    pub fn name(self) -> &'static str {
        Kind::ALL
            .iter()
            .find(|(k, _)| *k == self)
            .map_or("", |(_, n)| n)
    }

    /// Order `d` of the phase difference the estimator is built on
    /// (2 for the Allan kinds, 3 for the Hadamard kinds).
    #[must_use]
    pub fn difference_order(self) -> u32 {
        match self {
            Kind::Hadamard | Kind::OverlappingHadamard => 3,
            _ => 2,
        }
    }

    /// Number of terms the estimator averages for averaging factor `m` on a
    /// phase series of length `n_phase`; `None` when `m` is too large for
    /// the data (fewer than two terms, or beyond half the record for the
    /// total variance).
    #[must_use]
    pub fn terms(self, n_phase: usize, m: usize) -> Option<usize> {
        if m == 0 || n_phase < 3 {
            return None;
        }
        let n = match self {
            Kind::Standard => ((n_phase - 1) / m).checked_sub(1)?,
            Kind::Overlapping => n_phase.checked_sub(2 * m)?,
            Kind::Modified | Kind::Time => (n_phase + 1).checked_sub(3 * m)?,
            Kind::Hadamard => ((n_phase - 1) / m).checked_sub(2)?,
            Kind::OverlappingHadamard => n_phase.checked_sub(3 * m)?,
            Kind::Total => {
                if 2 * m > n_phase - 1 {
                    return None;
                }
                n_phase - 2
            }
        };
        (n >= 2).then_some(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for (k, n) in Kind::ALL {
            assert_eq!(Kind::from_name(n).unwrap(), k);
            assert_eq!(k.name(), n);
        }
        let err = Kind::from_name("allan").unwrap_err().to_string();
        assert!(err.contains("overlapping_hadamard"), "{err}");
    }

    #[test]
    fn term_counts_match_allantools_on_phase_dat() {
        // PHASE.DAT has 1001 phase points; counts from the NBS14 table.
        let n = 1001;
        assert_eq!(Kind::Standard.terms(n, 10), Some(99));
        assert_eq!(Kind::Standard.terms(n, 100), Some(9));
        assert_eq!(Kind::Overlapping.terms(n, 100), Some(801));
        assert_eq!(Kind::Modified.terms(n, 100), Some(702));
        assert_eq!(Kind::Hadamard.terms(n, 100), Some(8));
        assert_eq!(Kind::OverlappingHadamard.terms(n, 100), Some(701));
        assert_eq!(Kind::Total.terms(n, 100), Some(999));
        assert_eq!(Kind::Total.terms(n, 501), None);
        assert_eq!(Kind::Overlapping.terms(n, 500), None);
    }
}
