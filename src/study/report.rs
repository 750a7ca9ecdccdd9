//! `report.html`: one self-contained page of a study to mail — the figures embedded as
//! PNG data, the metrics of every run side by side with each metric's definition, unit
//! and window (from [`crate::metrics::DEFINITIONS`]), the step figures, the scenario
//! file's text, the FMUs' GUIDs and versions, the commit and the wall times.
//!
//! Owns: the page's markup. Must not compute figures or metrics (they come in finished)
//! and must not reference anything outside the page (no links to files, no network).

use std::fmt::Write as _;
use std::path::PathBuf;

use super::{PAPER_DI_OSC, PAPER_DN_T23, PAPER_T_CONV, Provenance, RunResult, startup_figures, step_figures};
use crate::metrics::{DEFINITIONS, StepKind, definition};
use csifoc_master::scenario::Scenario;

/// HTML-escape text.
pub fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            c => o.push(c),
        }
    }
    o
}

/// Standard base64 (RFC 4648, with padding), by the `base64` crate.
pub fn base64(data: &[u8]) -> String {
    use base64::Engine as _;
    base64::engine::general_purpose::STANDARD.encode(data)
}

pub(crate) const STYLE: &str = "body{font-family:'DejaVu Sans',Verdana,sans-serif;max-width:1100px;margin:1.5em auto;\
padding:0 1em;color:#222;line-height:1.4}h1{font-size:1.5em}h2{font-size:1.2em;margin-top:1.6em;\
border-bottom:1px solid #ccc}table{border-collapse:collapse;margin:.5em 0;font-size:.9em}\
td,th{border:1px solid #ccc;padding:.25em .5em;vertical-align:top}th{background:#f3f3f3;text-align:left}\
td.num{text-align:right;font-family:'DejaVu Sans Mono',monospace;white-space:nowrap}\
pre{background:#f7f7f7;border:1px solid #ddd;padding:.6em;overflow-x:auto;font-size:.85em}\
figure{margin:1em 0}figure img{max-width:100%;border:1px solid #ddd}figcaption{font-size:.9em;color:#444}\
.na{color:#888}";

fn cell(f: &super::Figure, digits: usize) -> String {
    match f.status {
        "value" => format!("<td class=\"num\">{}</td>", esc(&super::fmt_value(f.value.unwrap_or(f64::NAN), digits))),
        s => format!("<td class=\"num na\">{s}</td>"),
    }
}

/// The page.
pub fn html(
    scenario: &Scenario,
    source: Option<(&str, &str)>,
    results: &[RunResult],
    prov: &Provenance,
    figures: &[PathBuf],
    table: &str,
) -> String {
    let mut h = String::new();
    let title = format!("csifoc study \u{201c}{}\u{201d}", scenario.name);
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title><style>{STYLE}</style></head><body>\n",
        esc(&title)
    );
    let _ = writeln!(h, "<h1>{}</h1>\n<p>{}</p>", esc(&title), esc(&scenario.description));
    let runs: Vec<&str> = results.iter().map(|r| r.name.as_str()).collect();
    let _ = writeln!(
        h,
        "<p>Runs: {} (the method is the scenario as written; every other run is a variant of it). \
         Simulated {} s to {} s, communication step {} s, trace every {} s.</p>",
        esc(&runs.join(", ")),
        scenario.start_time,
        scenario.stop_time,
        scenario.step,
        scenario.output_interval
    );

    // metrics, method against baseline
    let paper = results.iter().any(|r| r.paper_reference);
    if results.iter().any(|r| r.metrics.is_some()) {
        h.push_str("<h2>Startup metrics</h2>\n<table><tr><th>metric</th><th>unit</th>");
        for r in results {
            let _ = write!(h, "<th>{}</th>", esc(&r.name));
        }
        if paper {
            h.push_str("<th>paper</th>");
        }
        h.push_str("<th>window</th><th>definition</th></tr>\n");
        let per_run: Vec<_> = results.iter().map(startup_figures).collect();
        for (k, key) in ["dn_t12", "dn_t23", "dn_switch", "di_osc", "t_conv", "angle_err_deg"].iter().enumerate() {
            let d = definition(key).expect("every startup metric has a definition");
            let _ = write!(h, "<tr><th>{key}</th><td>{}</td>", esc(d.unit));
            for figs in &per_run {
                match figs.get(k) {
                    Some((_, f)) => h.push_str(&cell(f, if *key == "di_osc" { 4 } else { 3 })),
                    None => h.push_str("<td class=\"num na\">-</td>"),
                }
            }
            if paper {
                let p = match *key {
                    "dn_t23" => format!("{PAPER_DN_T23}"),
                    "di_osc" => format!("{PAPER_DI_OSC}"),
                    "t_conv" => format!("{PAPER_T_CONV}"),
                    "dn_t12" => "~0".into(),
                    _ => "-".into(),
                };
                let _ = write!(h, "<td class=\"num\">{p}</td>");
            }
            let _ = writeln!(h, "<td>{}</td><td>{}</td></tr>", esc(d.window), esc(d.definition));
        }
        h.push_str("</table>\n");
        if let Some(tl) = results.first().and_then(|r| r.timeline) {
            let _ = writeln!(
                h,
                "<p>Timeline of the method: t_terminal2 = {} s, t_terminal3 = {} s, until = {} s, n_ref = {} rpm, \
                 final window {} s.</p>",
                tl.t_terminal2, tl.t_terminal3, tl.stop, tl.n_ref, tl.window
            );
        }
    }
    if results.iter().any(|r| !r.steps.is_empty()) {
        h.push_str("<h2>Steps after the startup</h2>\n<table><tr><th>run</th><th>step</th><th>t [s]</th><th>from &rarr; to</th>");
        let keys = ["rise_time", "overshoot_pct", "settling_time", "dip_rpm", "recovery_time"];
        for k in keys {
            let _ = write!(h, "<th>{k} [{}]</th>", esc(definition(k).map_or("", |d| d.unit)));
        }
        h.push_str("</tr>\n");
        for r in results {
            for m in &r.steps {
                let (kind, u) = match m.step.kind {
                    StepKind::SpeedRef => ("speed reference", "rpm"),
                    StepKind::LoadTorque => ("load torque", "N\u{b7}m"),
                };
                let _ = write!(
                    h,
                    "<tr><td>{}</td><td>{kind}</td><td class=\"num\">{}</td><td class=\"num\">{} &rarr; {} {u}</td>",
                    esc(&r.name),
                    m.step.time,
                    m.step.from,
                    m.step.to
                );
                for (k, f) in step_figures(m) {
                    h.push_str(&cell(&f, if k == "overshoot_pct" { 2 } else { 3 }));
                }
                h.push_str("</tr>\n");
            }
        }
        h.push_str("</table>\n<table><tr><th>metric</th><th>unit</th><th>window</th><th>definition</th></tr>\n");
        for d in DEFINITIONS.iter().skip(6) {
            let _ = writeln!(
                h,
                "<tr><th>{}</th><td>{}</td><td>{}</td><td>{}</td></tr>",
                d.key,
                esc(d.unit),
                esc(d.window),
                esc(d.definition)
            );
        }
        h.push_str("</table>\n");
    }

    // figures: the two-column PNGs, embedded
    h.push_str("<h2>Figures</h2>\n");
    for p in figures.iter().filter(|p| {
        p.extension().is_some_and(|e| e == "png")
            && !p.file_stem().is_some_and(|s| s.to_string_lossy().ends_with("-1col"))
    }) {
        let Ok(bytes) = std::fs::read(p) else { continue };
        let stem = p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let _ = writeln!(
            h,
            "<figure><img alt=\"{stem}\" src=\"data:image/png;base64,{}\"><figcaption>{} \
             (beside this page: {stem}.png and {stem}.svg at two columns, {stem}-1col.png and {stem}-1col.svg at one)</figcaption></figure>",
            base64(&bytes),
            esc(caption(&stem))
        );
    }

    // provenance
    h.push_str("<h2>Provenance</h2>\n<table>");
    let _ = writeln!(h, "<tr><th>tool</th><td>{}</td></tr>", esc(&prov.tool));
    let _ = writeln!(h, "<tr><th>commit</th><td>{}</td></tr>", esc(&prov.commit));
    let total: f64 = results.iter().map(|r| r.wall).sum();
    let span = scenario.stop_time - scenario.start_time;
    let walls: Vec<String> =
        results.iter().map(|r| format!("{} {:.2} s ({:.0}x real time)", r.name, r.wall, span / r.wall)).collect();
    let _ = writeln!(h, "<tr><th>wall time</th><td>{:.2} s: {}</td></tr></table>", total, esc(&walls.join(", ")));
    h.push_str("<table><tr><th>instance</th><th>model</th><th>GUID</th><th>version</th><th>generation tool</th><th>FMI</th><th>archive</th></tr>\n");
    for f in &prov.fmus {
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td>{}</td><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            esc(&f.instance),
            esc(&f.model_name),
            esc(&f.guid),
            esc(&f.version),
            esc(&f.generation_tool),
            esc(&f.fmi_version),
            esc(&f.file)
        );
    }
    h.push_str("</table>\n");
    for r in results {
        let ps: Vec<String> = r.parameters.iter().map(|(k, v)| format!("{k} = {v}")).collect();
        let set = if ps.is_empty() { "none (the FMUs' defaults)".to_string() } else { ps.join(", ") };
        let all: Vec<String> = r.parameters_in_effect.iter().map(|(k, v)| format!("{k} = {v}")).collect();
        let _ = writeln!(
            h,
            "<details><summary>Run {}: start values set: <code>{}</code></summary><p>Every parameter in effect: <code>{}</code></p></details>",
            esc(&r.name),
            esc(&set),
            esc(&all.join(", "))
        );
    }

    h.push_str("<h2>Scenario file</h2>\n");
    match source {
        Some((name, text)) => {
            let _ = writeln!(h, "<p>{}</p><pre>{}</pre>", esc(name), esc(text));
        }
        None => {
            let _ = writeln!(
                h,
                "<p>The scenario file's text was not passed to the report; as parsed:</p><pre>{}</pre>",
                esc(&format!("{scenario:#?}"))
            );
        }
    }
    let _ = writeln!(h, "<h2>The table as printed</h2>\n<pre>{}</pre>", esc(table));
    h.push_str("</body></html>\n");
    h
}

/// What a figure shows, for its caption.
pub fn caption(stem: &str) -> &'static str {
    match stem {
        "speed" => {
            "True speed n, estimated speed n_est and the reference n_ref of every run on shared axes, and the speed error; the strip above gives each run's controller modes, the faint bands the method's."
        }
        "angles" => {
            "Angle errors against the true electrical angle, unwrapped, in degrees: theta_ctrl - theta_e of every run, then per run the estimated and virtual angle errors and theta_comp, with theta_ctrl - theta_e drawn on top (per-run panels share one scale)."
        }
        "transition" => {
            "The transition: from t_terminal2 - 0.2 s to 0.5 s after the method becomes sensorless; speed with reference, control angle error, true i_q."
        }
        "currents" => {
            "Phase currents into the cable: their envelope (min and max of i_a, i_b, i_c per pixel) over the run, and the last three electrical periods of each run."
        }
        "steps" => {
            "Every speed-reference and load-torque step after the startup: the true speed of every run and the reference, from 0.2 s before the step to 0.5 s after the method settles, with the method's step figures in the panel's title."
        }
        "tracking" => {
            "Tracking errors of the q-current loop (control frame) and of the DC-link current loop, the DC-link voltage and the true motor d/q currents."
        }
        _ => "",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc_4648_vectors() {
        for (i, o) in [("", ""), ("f", "Zg=="), ("fo", "Zm8="), ("foo", "Zm9v"), ("foobar", "Zm9vYmFy")] {
            assert_eq!(base64(i.as_bytes()), o);
        }
    }

    #[test]
    fn escaping_neutralizes_markup() {
        assert_eq!(esc("<a href=\"x\">&'"), "&lt;a href=&quot;x&quot;&gt;&amp;&#39;");
    }
}
