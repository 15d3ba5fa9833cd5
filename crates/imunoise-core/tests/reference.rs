//! The core against published reference values.
//!
//! * NBS14 10- and 1000-point sets: NIST SP 1065 (2008) pp. 107-108, the
//!   tables allantools' `tests/nbs14` check (tolerance 1e-4 relative, as
//!   upstream). The 1000-point set is regenerated here from its published
//!   generator.
//! * PHASE.DAT with Stable32 1.60 octave results (deviation, count, noise
//!   alpha): read from `../shared/data/allan_reference/allantools/phasedat`
//!   when that folder is present; skipped with a message otherwise.
//! * Exact sequences (VECTORS.md section 6): an alternating rate and a
//!   linear ramp, whose Allan deviations are known in closed form.

// Published values are written digit for digit as printed in their sources.
#![allow(clippy::unreadable_literal)]

use std::path::{Path, PathBuf};

use imunoise_core::allan::{analyze, Input, Kind, NoiseChoice, Options, Point};
use ndarray::Array1;

fn opts(kind: Kind, input: Input) -> Options {
    Options {
        kind,
        input,
        rate: 1.0,
        noise: NoiseChoice::Auto,
        edf: true,
    }
}

fn dev(p: &Point) -> f64 {
    p.var.sqrt()
}

fn close(got: f64, want: f64, rel: f64) -> bool {
    (got - want).abs() <= rel * want.abs()
}

const NBS10_PHASE: [f64; 10] = [
    0.0, 103.11111, 123.22222, 157.33333, 166.44444, 48.55555, -96.33333, -2.22222, 111.88889, 0.0,
];
const NBS10_FREQ: [f64; 9] = [
    892.0, 809.0, 823.0, 798.0, 671.0, 644.0, 883.0, 903.0, 677.0,
];

#[test]
fn nbs14_ten_point_both_inputs() {
    // (kind, dev at tau=1, dev at tau=2): SP 1065 p. 107.
    let table = [
        (Kind::Standard, 91.22945, 115.8082),
        (Kind::Overlapping, 91.22945, 85.95287),
        (Kind::Modified, 91.22945, 74.78849),
        (Kind::Total, 91.22945, 93.90379),
        (Kind::Hadamard, 70.80608, 116.7980),
        (Kind::OverlappingHadamard, 70.80607, 85.61487),
        (Kind::Time, 52.67135, 86.35831),
    ];
    let freq = Array1::from(NBS10_FREQ.to_vec());
    let phase = Array1::from(NBS10_PHASE.to_vec());
    for (kind, d1, d2) in table {
        for (data, input) in [(&freq, Input::Rate), (&phase, Input::Angle)] {
            let pts = analyze(data.view(), &[1, 2], &opts(kind, input)).unwrap();
            assert_eq!(pts.len(), 2, "{kind:?} {input:?}");
            assert!(
                close(dev(&pts[0]), d1, 1e-4),
                "{kind:?} {input:?} tau=1: {}",
                dev(&pts[0])
            );
            assert!(
                close(dev(&pts[1]), d2, 1e-4),
                "{kind:?} {input:?} tau=2: {}",
                dev(&pts[1])
            );
        }
    }
}

/// The 1000-point set: `n_0 = 1234567890`, `n_{i+1} = 16807 n_i mod (2^31 - 1)`,
/// `y_i = n_i / (2^31 - 1)`, `i = 0..999`.
fn nbs14_1000() -> Vec<f64> {
    lcg(1000)
}

/// The NBS14 generator run for `len` values (uniform on (0, 1)).
fn lcg(len: usize) -> Vec<f64> {
    let mut n: u64 = 1_234_567_890;
    (0..len)
        .map(|_| {
            let y = n as f64 / 2_147_483_647.0;
            n = (16807 * n) % 2_147_483_647;
            y
        })
        .collect()
}

#[test]
fn nbs14_thousand_point() {
    let y = nbs14_1000();
    assert!(close(y[0], 0.574_890_47, 1e-8));
    // (kind, devs at tau = 1, 10, 100, counts): SP 1065 p. 108, counts as allantools.
    let table: [(Kind, [f64; 3], Option<[usize; 3]>); 7] = [
        (
            Kind::Standard,
            [2.922319e-01, 9.965736e-02, 3.897804e-02],
            Some([999, 99, 9]),
        ),
        (
            Kind::Overlapping,
            [2.922319e-01, 9.159953e-02, 3.241343e-02],
            Some([999, 981, 801]),
        ),
        (
            Kind::Modified,
            [2.922319e-01, 6.172376e-02, 2.170921e-02],
            Some([999, 972, 702]),
        ),
        (
            Kind::Total,
            [2.922319e-01, 9.134743e-02, 3.406530e-02],
            Some([999, 999, 999]),
        ),
        (
            Kind::Hadamard,
            [2.943883e-01, 1.052754e-01, 3.910860e-02],
            Some([998, 98, 8]),
        ),
        (
            Kind::OverlappingHadamard,
            [2.943883e-01, 9.581083e-02, 3.237638e-02],
            Some([998, 971, 701]),
        ),
        (Kind::Time, [1.687202e-01, 3.563623e-01, 1.253382e+00], None),
    ];
    let data = Array1::from(y);
    for (kind, devs, counts) in table {
        let pts = analyze(data.view(), &[1, 10, 100], &opts(kind, Input::Rate)).unwrap();
        for (i, p) in pts.iter().enumerate() {
            assert!(
                close(dev(p), devs[i], 1e-4),
                "{kind:?} m={}: {}",
                p.m,
                dev(p)
            );
            if let Some(c) = counts {
                assert_eq!(p.n, c[i], "{kind:?} m={}", p.m);
            }
        }
    }
}

#[test]
fn alternating_rate_is_exact() {
    // y = +1, -1, ...: OADEV(m) = sqrt(2)/m for odd m, exactly 0 for even m.
    let y = Array1::from_iter((0..1000).map(|k| if k % 2 == 0 { 1.0 } else { -1.0 }));
    let ms: Vec<usize> = (1..=10).collect();
    let pts = analyze(y.view(), &ms, &opts(Kind::Overlapping, Input::Rate)).unwrap();
    for p in &pts {
        if p.m % 2 == 0 {
            assert!(p.var.abs() < 1e-24, "m={} var={}", p.m, p.var);
        } else {
            assert!(close(dev(p), 2f64.sqrt() / p.m as f64, 1e-12), "m={}", p.m);
        }
    }
    let counts: Vec<usize> = pts.iter().filter(|p| p.m % 2 == 1).map(|p| p.n).collect();
    assert_eq!(counts, vec![999, 995, 991, 987, 983]);
}

#[test]
fn rate_ramp_is_exact() {
    // y_k = a k: ADEV(tau) = a tau / sqrt(2) for every estimator of order 2.
    let a = 0.01;
    let y = Array1::from_iter((0..4000).map(|k| a * f64::from(k)));
    // (The total variance's reflection is exact for a rate offset, not a
    // ramp, so it is not in this list.)
    for kind in [Kind::Standard, Kind::Overlapping, Kind::Modified] {
        let pts = analyze(y.view(), &[1, 2, 4, 8, 16], &opts(kind, Input::Rate)).unwrap();
        for p in &pts {
            let want = a * p.m as f64 / 2f64.sqrt();
            assert!(
                close(dev(p), want, 1e-9),
                "{kind:?} m={}: {} vs {want}",
                p.m,
                dev(p)
            );
        }
    }
    // Hadamard variances are blind to a linear rate drift.
    let pts = analyze(
        y.view(),
        &[1, 4, 16],
        &opts(Kind::OverlappingHadamard, Input::Rate),
    )
    .unwrap();
    assert!(pts.iter().all(|p| p.var < 1e-20));
}

#[test]
fn large_offset_changes_nothing() {
    // A 1000 deg/s offset on 2e6 samples: same deviation as without.
    let y = lcg(2_000_000);
    let plain = Array1::from(y.clone());
    let offset = Array1::from_iter(y.iter().map(|v| v + 1000.0));
    let ms = [1, 10, 1000, 100_000, 600_000];
    let o = opts(Kind::Overlapping, Input::Rate);
    let a = analyze(plain.view(), &ms, &o).unwrap();
    let b = analyze(offset.view(), &ms, &o).unwrap();
    for (p, q) in a.iter().zip(&b) {
        assert!(
            close(q.var, p.var, 1e-9),
            "m={}: {} vs {}",
            p.m,
            q.var,
            p.var
        );
    }
}

fn phasedat_dir() -> Option<PathBuf> {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/allan_reference/allantools/phasedat");
    if d.is_dir() {
        Some(d)
    } else {
        eprintln!(
            "skipped: {} is absent (the shared reference data)",
            d.display()
        );
        None
    }
}

/// Rows `(af, n, alpha, min, sigma, max)` of a Stable32 result file.
fn stable32(path: &Path) -> Vec<(usize, usize, i32, f64, f64, f64)> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| !l.trim_start().starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            (
                f[0].parse().unwrap(),
                f[2].parse().unwrap(),
                f[3].parse().unwrap(),
                f[4].parse().unwrap(),
                f[5].parse().unwrap(),
                f[6].parse().unwrap(),
            )
        })
        .collect()
}

fn phase_dat(dir: &Path) -> Vec<f64> {
    std::fs::read_to_string(dir.join("PHASE.DAT"))
        .unwrap()
        .lines()
        .filter(|l| !l.trim_start().starts_with('#') && !l.trim().is_empty())
        .map(|l| l.trim().parse().unwrap())
        .collect()
}

#[test]
fn phase_dat_against_stable32_octave() {
    let Some(dir) = phasedat_dir() else { return };
    let x = Array1::from(phase_dat(&dir));
    assert_eq!(x.len(), 1001);
    let files = [
        ("phase_dat_adev_octave.txt", Kind::Standard),
        ("phase_dat_oadev_octave.txt", Kind::Overlapping),
        ("phase_dat_mdev_octave.txt", Kind::Modified),
        ("phase_dat_tdev_octave.txt", Kind::Time),
        ("phase_dat_hdev_octave.txt", Kind::Hadamard),
        ("phase_dat_ohdev_octave.txt", Kind::OverlappingHadamard),
        ("phase_dat_totdev_octave.txt", Kind::Total),
    ];
    for (file, kind) in files {
        let rows = stable32(&dir.join(file));
        let ms: Vec<usize> = rows.iter().map(|r| r.0).collect();
        let pts = analyze(x.view(), &ms, &opts(kind, Input::Angle)).unwrap();
        assert_eq!(pts.len(), rows.len(), "{file}");
        for (p, r) in pts.iter().zip(&rows) {
            assert_eq!(p.m, r.0);
            assert!(
                close(dev(p), r.4, 1e-4),
                "{file} AF={}: {} vs {}",
                r.0,
                dev(p),
                r.4
            );
            // Stable32 counts the total variance's terms as N - 2 as well.
            assert_eq!(p.n, r.1, "{file} AF={}", r.0);
            assert_eq!(p.alpha, Some(r.2), "{file} AF={}: noise alpha", r.0);
        }
    }
}
