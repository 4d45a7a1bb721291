//! The report as one self-contained HTML page: metric tables and inline SVG charts, no external URLs.

use super::svg::{bar_chart, line_chart, timeline, Series};
use super::Report;
use std::fmt::Write;

const REF_COLOR: &str = "#1f77b4";
const GEN_COLOR: &str = "#d62728";
const ONSET_COLOR: &str = "#555555";

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

fn num(v: f64) -> String {
    if v == 0.0 || (v.abs() >= 1e-3 && v.abs() < 1e6) {
        format!("{v:.4}")
    } else {
        format!("{v:.3e}")
    }
}

fn opt(v: Option<f64>) -> String {
    v.map(num).unwrap_or_else(|| "–".into())
}

fn row(html: &mut String, cells: &[String]) {
    html.push_str("<tr>");
    for c in cells {
        let _ = write!(html, "<td>{c}</td>");
    }
    html.push_str("</tr>");
}

fn summary_table(html: &mut String, r: &Report) {
    html.push_str(
        "<h2>Metrics</h2><table><tr><th>metric</th><th>reference</th><th>generated</th><th>note</th></tr>",
    );
    let fgd = r.fgd_raw.map(|f| num(f.distance)).unwrap_or_else(|| "–".into());
    let windows = format!(
        "raw space, {}-frame windows of 13 upper-body joints (stride {}), {} / {} windows",
        r.config.window.frames, r.config.window.stride, r.fgd_raw_windows.0, r.fgd_raw_windows.1
    );
    row(html, &["FGD (raw)".into(), "0".into(), fgd, windows]);
    if let Some(f) = r.fgd_latent {
        row(
            html,
            &[
                "FGD (latent)".into(),
                "0".into(),
                num(f.distance),
                format!("extractor features: {}", r.latent_extractor.as_deref().unwrap_or("?")),
            ],
        );
    }
    if let Some(a) = r.emotion_accuracy {
        let classifier = r.emotion_classifier.as_deref().unwrap_or("?");
        let note = format!("{classifier} classifier on the latent features, {} windows", a.windows);
        row(
            html,
            &[
                "Emotion accuracy (each take in its own emotion)".into(),
                num(a.reference),
                num(a.generated),
                note,
            ],
        );
    }
    let bc_note = format!(
        "σ = {} s, order {}, EMAGE BC (×1, tables print ×10)",
        r.config.beat.sigma_s, r.config.beat.order
    );
    row(html, &["Beat consistency".into(), opt(r.bc_reference), opt(r.bc_generated), bc_note]);
    let shift_note = format!(
        "the same motion against its speech moved by {:.0}% of the take (lower = follows the speech)",
        100.0 * r.config.shift_fraction
    );
    row(
        html,
        &["BC, shifted speech".into(), opt(r.bc_reference_shifted), opt(r.bc_generated_shifted), shift_note],
    );
    row(
        html,
        &[
            "L1div".into(),
            num(r.l1div_reference),
            num(r.l1div_generated),
            "mean per-frame L1 to the mean pose".into(),
        ],
    );
    let ms = |m: super::MeanStd| format!("{} ± {}", num(m.mean), num(m.std));
    row(
        html,
        &[
            "Jerk".into(),
            ms(r.jerk_reference),
            ms(r.jerk_generated),
            "units/s³, mean ± std over takes".into(),
        ],
    );
    let acc = [ms(r.acceleration_reference), ms(r.acceleration_generated)];
    row(html, &["Acceleration".into(), acc[0].clone(), acc[1].clone(), "units/s²".into()]);
    row(
        html,
        &[
            "Hellinger (velocity)".into(),
            "0".into(),
            num(r.hellinger_velocity),
            "0 = same speed distribution".into(),
        ],
    );
    html.push_str("</table>");
}

fn pair_table(html: &mut String, r: &Report) {
    html.push_str(
        "<h2>Takes</h2><table><tr><th>take</th><th>emotion</th><th>frames</th><th>BC ref</th><th>BC gen</th>\
         <th>MSE</th><th>jerk ref</th><th>jerk gen</th></tr>",
    );
    for p in &r.pairs {
        row(
            html,
            &[
                esc(&p.name),
                esc(p.emotion.as_deref().unwrap_or("–")),
                p.frames.to_string(),
                opt(p.bc_reference),
                opt(p.bc_generated),
                num(p.mse),
                num(p.jerk_reference),
                num(p.jerk_generated),
            ],
        );
    }
    html.push_str("</table>");
    if !r.unpaired.is_empty() {
        let names: Vec<String> = r.unpaired.iter().map(|n| esc(n)).collect();
        let _ = write!(html, "<p>Not paired (skipped): {}</p>", names.join(", "));
    }
}

fn charts(html: &mut String, r: &Report) {
    html.push_str("<h2>Plots</h2><div class=\"charts\">");
    let w = r.config.bins.width;
    let to_points =
        |h: &[f64]| h.iter().enumerate().map(|(i, &v)| ((i as f64 + 0.5) * w, v)).collect::<Vec<_>>();
    let (pr, pg) = (to_points(&r.velocity_histogram_reference), to_points(&r.velocity_histogram_generated));
    html.push_str(&line_chart(
        "Joint speed histogram",
        "speed (units/s)",
        "fraction of joint-frames",
        &[
            Series { name: "reference", color: REF_COLOR, data: &pr[..] },
            Series { name: "generated", color: GEN_COLOR, data: &pg[..] },
        ],
    ));
    let emotions: Vec<String> = r.mse_per_emotion.iter().map(|(e, _, n)| format!("{e} ({n})")).collect();
    let mse: Vec<f64> = r.mse_per_emotion.iter().map(|(_, v, _)| *v).collect();
    if !emotions.is_empty() {
        html.push_str(&bar_chart(
            "Position MSE per emotion",
            "MSE (units²)",
            &emotions,
            &[Series { name: "generated vs reference", color: GEN_COLOR, data: &mse[..] }],
        ));
    }
    let names: Vec<String> = r.pairs.iter().map(|p| p.name.clone()).collect();
    let bc_r: Vec<f64> = r.pairs.iter().map(|p| p.bc_reference.unwrap_or(f64::NAN)).collect();
    let bc_g: Vec<f64> = r.pairs.iter().map(|p| p.bc_generated.unwrap_or(f64::NAN)).collect();
    if r.bc_reference.is_some() {
        html.push_str(&bar_chart(
            "Beat consistency per take",
            "BC",
            &names,
            &[
                Series { name: "reference", color: REF_COLOR, data: &bc_r[..] },
                Series { name: "generated", color: GEN_COLOR, data: &bc_g[..] },
            ],
        ));
    }
    for p in r.pairs.iter().filter(|p| p.timeline.is_some()).take(3) {
        let t = p.timeline.as_ref().expect("filtered");
        let duration = (p.frames as f64 / p.fps).min(20.0);
        html.push_str(&timeline(
            &format!("Beats, first {duration:.0} s of {} ({})", p.name, t.joint),
            duration,
            &[
                Series { name: "onsets", color: ONSET_COLOR, data: &t.onsets_s[..] },
                Series { name: "reference", color: REF_COLOR, data: &t.reference_beats_s[..] },
                Series { name: "generated", color: GEN_COLOR, data: &t.generated_beats_s[..] },
            ],
        ));
    }
    html.push_str("</div>");
}

/// The whole page.
pub fn render(report: &Report) -> String {
    let mut html = String::from(
        "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>ohgesture evaluation</title><style>\
         body{font-family:sans-serif;margin:24px;color:#222}table{border-collapse:collapse;margin-bottom:16px}\
         td,th{border:1px solid #ccc;padding:4px 8px;text-align:left;font-size:13px}th{background:#f2f2f2}\
         .charts svg{margin:0 12px 12px 0;border:1px solid #ddd}</style></head><body>\
         <h1>ohgesture evaluation</h1>",
    );
    let _ = write!(html, "<p>{} paired takes.</p>", report.pairs.len());
    summary_table(&mut html, report);
    pair_table(&mut html, report);
    charts(&mut html, report);
    html.push_str("</body></html>\n");
    html
}
