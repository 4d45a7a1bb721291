//! The sweep's table as Markdown, JSON and a page with charts of quality against cost.

use super::{Point, Row};
use eval::report::svg::{line_chart, Series};
use std::fmt::Write;
use std::path::Path;

/// Column heads and how each row fills them.
const COLUMNS: [&str; 10] = [
    "setting",
    "s per 4 s",
    "BC",
    "BC gap",
    "FGD (AE)",
    "FGD (raw)",
    "jerk ×",
    "accel ×",
    "L1div",
    "emotion acc",
];

fn cells(row: &Row) -> [String; 10] {
    let opt = |v: Option<f64>, digits: usize| v.map_or("–".to_string(), |v| format!("{v:.digits$}"));
    [
        row.point.label(),
        format!("{:.2}", row.seconds_per_4s),
        opt(row.bc, 3),
        opt(row.bc_gap, 3),
        opt(row.fgd_latent, 1),
        opt(row.fgd_raw, 1),
        format!("{:.2}", row.jerk_ratio),
        format!("{:.2}", row.acceleration_ratio),
        format!("{:.0}", row.l1div),
        opt(row.emotion_accuracy, 3),
    ]
}

/// The table in Markdown, one row per point in sweep order.
pub fn markdown(rows: &[Row]) -> String {
    let mut md = format!("| {} |\n|{}\n", COLUMNS.join(" | "), "---|".repeat(COLUMNS.len()));
    for row in rows {
        let _ = writeln!(md, "| {} |", cells(row).join(" | "));
    }
    md
}

/// A page: the table (the `marked` point in bold) and, per metric, one line per DDIM η and one for
/// DDPM across the step counts at γ of the marked point (of the first row where the grid lacks it).
pub fn html(rows: &[Row], marked: Option<&Point>) -> String {
    let marked = marked.filter(|&p| rows.iter().any(|r| r.point == *p));
    let mut html = String::from(
        "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>ohgesture sampler sweep</title>\
         <style>body{font-family:sans-serif;margin:24px;color:#222}table{border-collapse:collapse}\
         td,th{border:1px solid #ccc;padding:3px 7px;font-size:13px;text-align:right}th{background:#f2f2f2}\
         td:first-child{text-align:left}tr.marked{font-weight:bold;background:#eef5ff}\
         svg{margin:12px 12px 0 0;border:1px solid #ddd}</style></head><body><h1>Quality against cost</h1>",
    );
    let guidance = marked.map(|p| p.guidance).or_else(|| rows.first().map(|r| r.point.guidance));
    if let Some(g) = guidance {
        html.push_str("<div>");
        let metrics: [(&str, Metric); 4] = [
            ("FGD (autoencoder features)", |r| r.fgd_latent),
            ("BC gap over shifted speech", |r| r.bc_gap),
            ("jerk / reference jerk", |r| Some(r.jerk_ratio)),
            ("emotion accuracy", |r| r.emotion_accuracy),
        ];
        for (name, metric) in metrics {
            html.push_str(&cost_chart(rows, g, name, metric));
        }
        html.push_str("</div>");
    }
    html.push_str("<table><tr>");
    COLUMNS.iter().for_each(|c| {
        let _ = write!(html, "<th>{c}</th>");
    });
    html.push_str("</tr>");
    for row in rows {
        let class = if Some(&row.point) == marked { " class=\"marked\"" } else { "" };
        let _ = write!(html, "<tr{class}>");
        cells(row).iter().for_each(|c| {
            let _ = write!(html, "<td>{c}</td>");
        });
        html.push_str("</tr>");
    }
    html.push_str("</table></body></html>\n");
    html
}

/// One figure of a row, if it was measured.
type Metric = fn(&Row) -> Option<f64>;

/// `metric` against seconds per 4 s at guidance `g`: a line per sampler family.
fn cost_chart(rows: &[Row], g: f32, name: &str, metric: Metric) -> String {
    const COLORS: [&str; 4] = ["#1f77b4", "#2ca02c", "#d62728", "#7f7f7f"];
    let mut families: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for row in rows.iter().filter(|r| r.point.guidance == g) {
        let family = match row.point.eta {
            Some(eta) => format!("DDIM η={eta}"),
            None => "DDPM".to_string(),
        };
        let Some(y) = metric(row) else { continue };
        match families.iter_mut().find(|(f, _)| *f == family) {
            Some((_, points)) => points.push((row.seconds_per_4s, y)),
            None => families.push((family, vec![(row.seconds_per_4s, y)])),
        }
    }
    families.iter_mut().for_each(|(_, p)| p.sort_by(|a, b| a.0.total_cmp(&b.0)));
    let series: Vec<Series<'_, [(f64, f64)]>> = families
        .iter()
        .zip(COLORS.iter().cycle())
        .map(|((family, points), color)| Series { name: family, color, data: &points[..] })
        .collect();
    line_chart(&format!("{name}, γ = {g}"), "seconds per 4 s of speech", name, &series)
}

/// `dir/sweep.json` (the rows), `dir/sweep.md` and `dir/sweep.html`, each written atomically.
pub fn write(rows: &[Row], marked: Option<&Point>, dir: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| anyhow::anyhow!("creating {}: {e}", dir.display()))?;
    let json = serde_json::json!({ "rows": rows, "marked": marked });
    fileio::write_atomic(&dir.join("sweep.json"), serde_json::to_string_pretty(&json)?.as_bytes())?;
    fileio::write_atomic(&dir.join("sweep.md"), markdown(rows).as_bytes())?;
    fileio::write_atomic(&dir.join("sweep.html"), html(rows, marked).as_bytes())?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(steps: usize, eta: Option<f64>, fgd: Option<f64>) -> Row {
        let sampler = if eta.is_some() { "ddim" } else { "ddpm" };
        Row {
            point: Point { sampler, steps, eta, guidance: 2.0, speech_guidance: 1.0 },
            bc: Some(0.8),
            bc_shifted: Some(0.7),
            bc_gap: Some(0.1),
            fgd_latent: fgd,
            fgd_raw: Some(300.0),
            jerk_ratio: 0.9,
            acceleration_ratio: 0.8,
            l1div: 700.0,
            l1div_reference: 900.0,
            emotion_accuracy: None,
            seconds_per_4s: steps as f64 * 0.01,
        }
    }

    #[test]
    fn the_table_has_a_row_per_point_and_dashes_for_what_was_not_measured() {
        let rows = [row(10, Some(0.0), Some(512.25)), row(1000, None, None)];
        let md = markdown(&rows);
        let lines: Vec<&str> = md.lines().collect();
        assert_eq!(lines.len(), 4, "{md}");
        assert_eq!(
            lines[2],
            "| DDIM-10 η=0 γ=2 | 0.10 | 0.800 | 0.100 | 512.2 | 300.0 | 0.90 | 0.80 | 700 | – |"
        );
        assert!(lines[3].starts_with("| DDPM-1000 γ=2 | 10.00 |") && lines[3].contains("| – |"));
    }

    #[test]
    fn the_page_marks_the_chosen_point_and_charts_each_family() {
        let rows =
            [row(10, Some(0.0), Some(500.0)), row(50, Some(0.0), Some(400.0)), row(1000, None, Some(300.0))];
        let page = html(&rows, Some(&rows[1].point));
        assert_eq!(page.matches("<tr class=\"marked\"><td>DDIM-50 η=0 γ=2</td>").count(), 1);
        assert_eq!(page.matches("<svg").count(), 4, "one chart per metric");
        assert!(page.contains("DDIM η=0") && page.contains("DDPM"));
        // A marked point outside the grid (generate's default, say) marks nothing and charts the grid's γ.
        let elsewhere = Point { guidance: 7.0, ..rows[1].point };
        assert_eq!(html(&rows, Some(&elsewhere)), html(&rows, None));
        let dir = tempfile::tempdir().unwrap();
        write(&rows, None, dir.path()).unwrap();
        let json: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.path().join("sweep.json")).unwrap()).unwrap();
        assert_eq!(json["rows"][2]["sampler"], "ddpm");
        assert!(json["rows"][2]["eta"].is_null() && json["marked"].is_null());
        assert_eq!(std::fs::read_to_string(dir.path().join("sweep.md")).unwrap(), markdown(&rows));
    }
}
