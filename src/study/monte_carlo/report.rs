//! A study's `report.html`: one self-contained page to read or mail — the pass rate with
//! its interval, the criteria and their failures, the distributions, every quantity's
//! spread with its definition, the worst runs with their drawn values and the files that
//! reproduce them, the figures embedded as PNG data, the scenario file's text, the
//! provenance and how the study ran.
//!
//! Owns: the page's markup. Must not compute anything (the summary comes in finished) and
//! must not reference anything outside the page (no links to files, no network).

use std::fmt::Write as _;

use super::summary::Summary;
use crate::fmt_value;
use crate::metrics::definition;
use crate::report::{STYLE, base64, esc};

/// What the study's page adds to the run report's style: figures side by side, pass/fail
/// colours, the headline.
const STYLE_EXTRA: &str = ".figs{display:flex;flex-wrap:wrap;gap:1em}figure{margin:0;width:520px}\
figure img{width:100%;max-width:none}.fail{color:#b00}.pass{color:#070}p.big{font-size:1.15em}";

/// One figure of the page: its caption and its PNG.
pub struct Embedded {
    /// What it shows.
    pub caption: String,
    /// The PNG file's bytes.
    pub png: Vec<u8>,
}

/// One of the worst runs as the page shows it.
pub struct WorstRun {
    /// `instance.variable = value` of each drawn value.
    pub drawn: Vec<(String, String)>,
    /// The run's scenario file, as written to `worst/`.
    pub scenario: String,
}

fn num(v: Option<f64>) -> String {
    v.map_or_else(|| "<span class=\"na\">n/a</span>".into(), |x| esc(&fmt_value(x, 4)))
}

/// A drawn value to 6 significant digits for reading (the exact value is in the run's file
/// and in runs.csv); integers and booleans as they are.
fn short(v: &str) -> String {
    match v.parse::<f64>() {
        Ok(x) if v.contains(['.', 'e']) => {
            format!("{x:.5e}").parse::<f64>().map_or_else(|_| v.to_string(), |r| r.to_string())
        }
        _ => v.to_string(),
    }
}

/// The page. `source` is the study file's name and text; `worst` follows `summary.worst`.
pub fn html(summary: &Summary, source: (&str, &str), worst: &[WorstRun], figures: &[Embedded]) -> String {
    let s = summary;
    let pct = |x: f64| format!("{:.1} %", 100.0 * x);
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>Study {}</title><style>{STYLE}{STYLE_EXTRA}</style>\
         </head><body>\n<h1>Monte Carlo study <code>{}</code></h1>\n",
        esc(&s.scenario),
        esc(&s.scenario)
    );
    let _ = writeln!(
        h,
        "<p class=\"big\"><b>{} of {} runs passed: {}</b> (Wilson score 95 % interval {} to {}); {} failed{}.</p>",
        s.passed,
        s.runs,
        pct(s.pass_rate),
        pct(s.pass_rate_wilson95.0),
        pct(s.pass_rate_wilson95.1),
        s.failed,
        if s.raised > 0 { format!(", {} of them could not finish", s.raised) } else { String::new() }
    );
    let _ = writeln!(
        h,
        "<p>Started only after an automatic restart of the controller (a safety net, counted on its own): {}.</p>",
        s.started_after_retry
    );
    let _ = writeln!(
        h,
        "<p>File <code>{}</code>, seed {}: run <i>k</i> draws from stream <i>k</i> of ChaCha8 seeded with it, so \
         each run depends only on the seed, its index and the table.</p>",
        esc(&s.file),
        s.seed
    );

    h += "<h2>Pass criteria</h2>\n<table><tr><th>criterion</th><th>runs that failed it</th></tr>\n";
    for c in &s.criteria {
        let _ = writeln!(h, "<tr><td><code>{}</code></td><td class=\"num\">{}</td></tr>", esc(&c.criterion), c.failed);
    }
    h += "</table>\n<p>A run passes when every criterion holds; a run without a value for a quantity (or that could \
          not finish) fails its criterion.</p>\n";

    h += "<h2>Varied</h2>\n<table><tr><th>variable</th><th>distribution (as written)</th></tr>\n";
    for v in &s.varied {
        let _ =
            writeln!(h, "<tr><td><code>{}</code></td><td><code>{}</code></td></tr>", esc(&v.key), esc(&v.distribution));
    }
    h += "</table>\n";

    h += "<h2>Quantities</h2>\n<table><tr><th>quantity</th><th>unit</th><th>min</th><th>p5</th><th>p25</th>\
          <th>median</th><th>p75</th><th>p95</th><th>p99</th><th>max</th><th>mean</th><th>n/a</th><th>definition</th></tr>\n";
    for q in &s.quantities {
        let p = |want: f64| q.percentiles.iter().find(|(k, _)| *k == want).map(|(_, v)| *v);
        let def = match definition(&q.name) {
            Some(d) => format!("{} Window: {}.", d.definition, d.window),
            None if q.name == "final_speed_error" => {
                "|n − n_ref| at the last communication point: the plant's speed against the controller's speed_ref."
                    .into()
            }
            None => "The output's value at the last communication point.".into(),
        };
        let _ = writeln!(
            h,
            "<tr><td><code>{}</code></td><td>{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td>\
             <td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td>\
             <td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td>{}</td></tr>",
            esc(&q.name),
            esc(&q.unit),
            num(q.min),
            num(p(5.0)),
            num(p(25.0)),
            num(p(50.0)),
            num(p(75.0)),
            num(p(95.0)),
            num(p(99.0)),
            num(q.max),
            num(q.mean),
            q.n_a,
            esc(&def)
        );
    }
    h += "</table>\n";

    let _ = write!(
        h,
        "<h2>The worst runs</h2>\n<p>The runs that could not finish, then those that failed, then by <code>{}</code> \
         from the largest. Each is an ordinary scenario file in <code>worst/</code>: <code>cargo run --release -- run \
         worst/&lt;file&gt;</code> reproduces it exactly, with the figures of a single run.</p>\n\
         <table><tr><th>#</th><th>run</th><th>{}</th><th>result</th><th>drawn (6 digits; exact in the file)</th>\
         <th>file</th></tr>\n",
        esc(&s.rank_by),
        esc(&s.rank_by)
    );
    for (w, run) in s.worst.iter().zip(worst) {
        let result = if w.pass {
            "<span class=\"pass\">passed</span>".to_string()
        } else {
            format!("<span class=\"fail\">failed</span>: {}", esc(&w.why))
        };
        let drawn: Vec<String> =
            run.drawn.iter().map(|(k, v)| format!("<code>{}</code>&nbsp;=&nbsp;{}", esc(k), esc(&short(v)))).collect();
        let _ = writeln!(
            h,
            "<tr><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td>{}</td><td>{}</td>\
             <td><code>{}</code></td></tr>",
            w.rank,
            w.run,
            num(w.rank_value),
            result,
            drawn.join("<br>"),
            esc(&w.file)
        );
    }
    h += "</table>\n";

    h += "<h2>Figures</h2>\n<div class=\"figs\">\n";
    for f in figures {
        let _ = writeln!(
            h,
            "<figure><img alt=\"{}\" src=\"data:image/png;base64,{}\"><figcaption>{}</figcaption></figure>",
            esc(&f.caption),
            base64(&f.png),
            esc(&f.caption)
        );
    }
    h += "</div>\n";

    if let Some(first) = worst.first() {
        let _ = write!(h, "<h2>The worst run's scenario file</h2>\n<pre>{}</pre>\n", esc(&first.scenario));
    }
    let _ = write!(h, "<h2>The study file</h2>\n<p><code>{}</code></p>\n<pre>{}</pre>\n", esc(source.0), esc(source.1));

    let p = &s.provenance;
    let _ = write!(
        h,
        "<h2>Provenance</h2>\n<table><tr><th>tool</th><td>{}</td></tr><tr><th>commit</th><td><code>{}</code></td></tr>\
         </table>\n<table><tr><th>instance</th><th>file</th><th>model</th><th>GUID</th><th>SHA-256</th></tr>\n",
        esc(&p.tool),
        esc(&p.commit)
    );
    for f in &p.fmus {
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td><code>{}</code></td><td>{}</td><td><code>{}</code></td><td><code>{}</code></td></tr>",
            esc(&f.instance),
            esc(&f.file),
            esc(&f.model_name),
            esc(&f.guid),
            esc(&f.sha256)
        );
    }
    let e = &s.execution;
    let _ = write!(
        h,
        "</table>\n<h2>Execution</h2>\n<p>Scheduler {}, {} worker{}: {:.1} s wall, {:.2} runs/s ({:.2} per worker), \
         {:.3} s per co-simulation. Only this paragraph depends on where and how the study ran.</p>\n</body></html>\n",
        esc(&e.scheduler),
        e.workers,
        if e.workers == 1 { "" } else { "s" },
        e.wall_s,
        e.runs_per_s,
        e.runs_per_s_per_worker,
        e.run_wall_mean_s
    );
    h
}
