//! The unit tests of the study figures: files, sizes, texts of at least 8 pt, bins, ticks,
//! the captions' counts, refused inputs and byte-identical output.
//!
//! Owns: these tests only. Must not touch: anything but what [`super`] and its modules
//! give the tests (it writes only to temporary folders).

use super::bins::bins;
use super::layout::Body;
use super::ticks::{labels_fit, log_label, log_ticks};
use super::*;
use crate::plots::PX_PER_PT;

/// A deterministic uniform draw in 0..1 (splitmix64).
fn uniform(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
}

/// A skewed sample like a study's dn_t23: log-normal around 3 rpm, the first 30 runs
/// failed (above 11 rpm, one at 300 rpm), the last 5 without a value.
fn skewed() -> (Vec<f64>, Vec<bool>) {
    let mut st = 7;
    let mut values = Vec::new();
    let mut failed = Vec::new();
    for i in 0..1000 {
        let (u1, u2) = (uniform(&mut st).max(1e-12), uniform(&mut st));
        let z = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
        let v = match i {
            0 => 300.0,
            1..30 => 11.5 + 40.0 * uniform(&mut st),
            995.. => f64::NAN,
            _ => (3.0 * (0.45 * z).exp()).min(10.9),
        };
        values.push(v);
        failed.push(i < 30 || i == 997);
    }
    (values, failed)
}

/// The histogram of [`skewed`] values, with the paper's 11 rpm limit.
fn dn_t23_histogram<'a>(values: &'a [f64], failed: &'a [bool]) -> Histogram<'a> {
    Histogram {
        title: "dn_t23 over 1000 runs".into(),
        x_label: "dn_t23 [rpm]".into(),
        values,
        failed,
        limits: vec![limit(11.0, "pass: <= 11 rpm")],
    }
}

fn limit(value: f64, label: &str) -> Limit {
    Limit { value, label: label.into() }
}

/// The width and height of a PNG [px].
fn png_size(path: &Path) -> (u32, u32) {
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).expect("the PNG opens")));
    let reader = dec.read_info().expect("a valid PNG");
    let info = reader.info();
    (info.width, info.height)
}

/// Every text of an SVG (user units of 1/300 in) is at least 8 pt.
fn assert_text_at_least_8_pt(svg: &str) {
    let sizes: Vec<f64> = svg
        .split("font-size=\"")
        .skip(1)
        .map(|rest| rest.split('"').next().and_then(|v| v.parse().ok()).expect("a size"))
        .collect();
    assert!(sizes.len() > 10, "{} texts", sizes.len());
    assert!(sizes.iter().all(|&px| px >= 8.0 * PX_PER_PT - 1e-6), "{sizes:?}");
}

fn one_column_px() -> u32 {
    (252.0 * PX_PER_PT).round() as u32
}

#[test]
fn a_histogram_is_written_as_png_and_svg_with_the_limit_inside_its_range() {
    let (values, failed) = skewed();
    let h = dn_t23_histogram(&values, &failed);
    let dir = tempfile::tempdir().expect("a temp dir");
    let paths = write_histogram(dir.path(), "dn_t23", &h).expect("written");
    assert_eq!(paths, vec![dir.path().join("dn_t23.svg"), dir.path().join("dn_t23.png")]);
    let (w, ht) = png_size(&paths[1]);
    assert_eq!(w, one_column_px());
    assert!(ht > w / 2 && ht < w, "{w} x {ht}");
    let svg = std::fs::read_to_string(&paths[0]).expect("the SVG reads");
    assert!(svg.contains("width=\"3.500in\""), "sized to the column");
    for text in ["dn_t23 over 1000 runs", "dn_t23 [rpm]", "pass: &lt;= 11 rpm", "passed", "failed", "runs"] {
        assert!(svg.contains(text), "the SVG shows {text:?}");
    }
    assert!(svg.contains("1000 runs, 31 failed, 5 n/a (no value, not binned)"), "the counts");
    assert_text_at_least_8_pt(&svg);
    let fig = histogram_figure(&h).expect("laid out");
    assert!(fig.x.lo < 11.0 && 11.0 < fig.x.hi, "the limit is on the axis");
    let Body::Histogram { bins: Some(b), .. } = &fig.body else { panic!("bins") };
    assert!((10..=60).contains(&b.counts.len()), "{} bins", b.counts.len());
    assert!(b.end() < 300.0 && b.overflow.0 + b.overflow.1 >= 1, "the 300 rpm outlier in the overflow bar: {b:?}");
    let (p, f): (usize, usize) = b.counts.iter().chain([&b.overflow]).fold((0, 0), |a, c| (a.0 + c.0, a.1 + c.1));
    assert_eq!((p + f, f), (995, 30), "every finite value is binned, the n/a one is not");
    assert!(svg.contains(": last bar"), "the caption says how many are beyond the bins");
}

#[test]
fn bins_have_a_round_width_and_cover_the_values_and_the_limits() {
    let values: Vec<f64> = (0..200).map(|i| 1.0 + i as f64 * 0.03).collect();
    let failed = vec![false; values.len()];
    let b = bins(&values, &failed, &[11.0]).expect("bins");
    assert!(b.start <= 1.0 && b.end() >= 11.0, "{b:?}");
    let m = b.width / 10f64.powf(b.width.log10().floor());
    assert!([1.0, 2.0, 2.5, 5.0].iter().any(|r| (m - r).abs() < 1e-9), "round width {}", b.width);
    assert!((b.start / b.width - (b.start / b.width).round()).abs() < 1e-9, "edges on multiples");
    assert_eq!(b.counts.iter().map(|c| c.0).sum::<usize>(), 200);
}

#[test]
fn a_histogram_of_equal_values_or_of_one_value_still_writes_a_figure() {
    let dir = tempfile::tempdir().expect("a temp dir");
    for (stem, values) in [("equal", vec![2.0; 50]), ("one", vec![0.0])] {
        let failed = vec![false; values.len()];
        let h = Histogram {
            title: "dn_t23".into(),
            x_label: "dn_t23 [rpm]".into(),
            values: &values,
            failed: &failed,
            limits: Vec::new(),
        };
        let fig = histogram_figure(&h).expect("laid out");
        assert!(fig.x.lo.is_finite() && fig.x.hi > fig.x.lo && fig.x.ticks.len() >= 2, "{:?}", fig.x);
        assert!(fig.x.lo < values[0] && values[0] < fig.x.hi);
        let Body::Histogram { bins: Some(b), .. } = &fig.body else { panic!("bins") };
        assert_eq!(b.counts.iter().filter(|c| c.0 > 0).count(), 1, "one bar");
        let paths = write_histogram(dir.path(), stem, &h).expect("written");
        assert_eq!(png_size(&paths[1]).0, one_column_px());
    }
}

#[test]
fn a_histogram_of_no_finite_value_still_writes_a_figure() {
    let values = [f64::NAN, f64::INFINITY, f64::NAN];
    let failed = [true, false, false];
    let h = Histogram {
        title: "t_conv over 3 runs".into(),
        x_label: "t_conv [s]".into(),
        values: &values,
        failed: &failed,
        limits: vec![limit(0.7, "pass: <= 0.7 s")],
    };
    let dir = tempfile::tempdir().expect("a temp dir");
    let paths = write_histogram(dir.path(), "t_conv", &h).expect("written");
    assert_eq!(png_size(&paths[1]).0, one_column_px());
    let svg = std::fs::read_to_string(&paths[0]).expect("the SVG reads");
    assert!(svg.contains(NO_VALUE_NOTE) && svg.contains("pass: &lt;= 0.7 s"));
    assert!(svg.contains("3 runs, 1 failed, 3 n/a"));
    assert!(!svg.contains("NaN") && !svg.contains("inf"), "no NaN axis");
    let empty = Histogram { values: &[], failed: &[], limits: Vec::new(), ..h };
    let paths = write_histogram(dir.path(), "empty", &empty).expect("written");
    assert!(std::fs::read_to_string(&paths[0]).expect("reads").contains(NO_VALUE_NOTE));
}

#[test]
fn inputs_that_do_not_match_are_refused_with_the_reason() {
    let dir = tempfile::tempdir().expect("a temp dir");
    let h = Histogram { title: "t".into(), x_label: "x".into(), values: &[1.0, 2.0], failed: &[false], limits: vec![] };
    assert!(write_histogram(dir.path(), "h", &h).expect_err("refused").contains("2 values but 1"));
    let h = Histogram { failed: &[false, false], limits: vec![limit(f64::NAN, "pass")], ..h };
    assert!(write_histogram(dir.path(), "h", &h).expect_err("refused").contains("not a finite"));
    let s = Scatter {
        title: "t".into(),
        x_label: "x".into(),
        y_label: "y".into(),
        x: &[1.0],
        y: &[1.0, 2.0],
        failed: &[false],
        log_x: false,
        y_limits: vec![],
    };
    assert!(write_scatter(dir.path(), "s", &s).is_err());
    assert!(std::fs::read_dir(dir.path()).expect("lists").next().is_none(), "nothing written");
}

fn sample_scatter<'a>(x: &'a [f64], y: &'a [f64], failed: &'a [bool]) -> Scatter<'a> {
    Scatter {
        title: "dn_t23 against the plant's R_c".into(),
        x_label: "plant.R_c [Ohm]".into(),
        y_label: "dn_t23 [rpm]".into(),
        x,
        y,
        failed,
        log_x: true,
        y_limits: vec![limit(11.0, "pass: <= 11 rpm")],
    }
}

/// x log-uniform 0.5..2, y the skewed sample with 12 runs without a value.
fn scatter_data() -> (Vec<f64>, Vec<f64>, Vec<bool>) {
    let (mut y, failed) = skewed();
    let mut st = 11;
    let x: Vec<f64> = (0..1000).map(|_| 0.5 * 4f64.powf(uniform(&mut st))).collect();
    for v in &mut y[983..] {
        *v = f64::NAN;
    }
    (x, y, failed)
}

#[test]
fn a_scatter_counts_the_runs_without_a_value() {
    let (x, y, failed) = scatter_data();
    let s = sample_scatter(&x, &y, &failed);
    let dir = tempfile::tempdir().expect("a temp dir");
    let paths = write_scatter(dir.path(), "rc", &s).expect("written");
    assert_eq!(png_size(&paths[1]).0, one_column_px());
    let svg = std::fs::read_to_string(&paths[0]).expect("the SVG reads");
    assert!(svg.contains("1000 runs, 31 failed, 17 runs without a value (not drawn)"), "the counts");
    assert_text_at_least_8_pt(&svg);
    for text in ["plant.R_c [Ohm]", "dn_t23 [rpm]", "pass: &lt;= 11 rpm", "passed", "failed"] {
        assert!(svg.contains(text), "the SVG shows {text:?}");
    }
    let fig = scatter_figure(&s).expect("laid out");
    let Body::Scatter { passed, failed: crosses, .. } = &fig.body else { panic!("a scatter") };
    assert_eq!(passed.len() + crosses.len(), 983);
    assert_eq!(crosses.len(), 30);
    assert!(fig.y.lo < 11.0 && fig.y.hi > 300.0, "the limit and the outlier are on the axis");
}

#[test]
fn a_logarithmic_axis_has_round_ticks_whose_labels_do_not_overlap() {
    let (lo, hi) = (0.5f64.log10() - 0.02, 2f64.log10() + 0.02);
    let t = log_ticks(lo, hi, 190.0);
    assert!(t.len() >= 3, "{t:?}");
    assert!(t.iter().any(|(_, l)| l == "1") && t.iter().any(|(_, l)| l == "0.5") && t.iter().any(|(_, l)| l == "2"));
    assert!(labels_fit(&t, lo, hi, 190.0, true));
    let wide = log_ticks(-6.0, 3.0, 190.0);
    assert!((3..=8).contains(&wide.len()) && labels_fit(&wide, -6.0, 3.0, 190.0, true), "{wide:?}");
    let narrow = log_ticks(1.01f64.log10(), 1.09f64.log10(), 190.0);
    assert!(narrow.len() >= 2 && narrow.iter().all(|(v, _)| v.is_finite()), "{narrow:?}");
    assert_eq!([log_label(0.6), log_label(1.5), log_label(100.0), log_label(2e-5)], ["0.6", "1.5", "100", "2e-5"]);
}

#[test]
fn a_scatter_without_any_value_still_writes_a_figure() {
    let x = [1.0, 2.0];
    let y = [f64::NAN, f64::NAN];
    let s = Scatter { log_x: false, ..sample_scatter(&x, &y, &[false, true]) };
    let dir = tempfile::tempdir().expect("a temp dir");
    let paths = write_scatter(dir.path(), "none", &s).expect("written");
    let svg = std::fs::read_to_string(&paths[0]).expect("reads");
    assert!(svg.contains(NO_VALUE_NOTE) && svg.contains("2 runs without a value"));
    assert!(!svg.contains("NaN"));
}

#[test]
fn the_same_input_gives_byte_identical_files() {
    let (values, failed) = skewed();
    let h = dn_t23_histogram(&values, &failed);
    let (x, y, sf) = scatter_data();
    let s = sample_scatter(&x, &y, &sf);
    let (a, b) = (tempfile::tempdir().expect("a temp dir"), tempfile::tempdir().expect("a temp dir"));
    let mut files = write_histogram(a.path(), "h", &h).expect("written");
    files.extend(write_scatter(a.path(), "s", &s).expect("written"));
    write_histogram(b.path(), "h", &h).expect("written");
    write_scatter(b.path(), "s", &s).expect("written");
    for f in files {
        let other = b.path().join(f.file_name().expect("a name"));
        assert_eq!(std::fs::read(&f).expect("reads"), std::fs::read(&other).expect("reads"), "{}", f.display());
    }
}
