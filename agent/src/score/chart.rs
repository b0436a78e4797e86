//! `summary.svg`: W, B and report accuracy per family with their Wilson 95 % intervals, for one run or two side by
//! side (`praxis compare`), drawn with plotters' SVG backend (no fonts are read: text sizes are estimated).

use plotters::prelude::*;

use super::{Rate, Summary};

/// The three figures drawn per family, and their colours (run 2 draws them lighter).
const METRICS: [(&str, RGBColor); 3] =
    [("W", RGBColor(52, 101, 164)), ("B", RGBColor(206, 92, 0)), ("report accuracy", RGBColor(78, 154, 6))];

/// The chart for `runs` (a label and a summary each; one run's label may be empty) as SVG text. Families are the
/// union of the runs' families, sorted, then `all`.
pub fn summary_svg(title: &str, runs: &[(&str, &Summary)]) -> String {
    let mut groups: Vec<String> = runs.iter().flat_map(|(_, s)| s.families.keys().cloned()).collect();
    groups.sort_unstable();
    groups.dedup();
    groups.push("all".into());
    let bars = METRICS.len() * runs.len().max(1);
    let width = (120 + groups.len() * (bars * 16 + 24)).max(640) as u32;
    let mut svg = String::new();
    // Drawing into a String cannot fail for want of a file; an error here would be plotters' own, and the chart is
    // then left as far as it got rather than failing the run whose figures are already written.
    let _ = draw(&mut svg, (width, 440), title, runs, &groups);
    svg
}

fn draw(
    svg: &mut String,
    size: (u32, u32),
    title: &str,
    runs: &[(&str, &Summary)],
    groups: &[String],
) -> Result<(), Box<dyn std::error::Error>> {
    let root = SVGBackend::with_string(svg, size).into_drawing_area();
    root.fill(&WHITE)?;
    // Room above 1.0 for the legend, so it never covers a bar.
    let top = 1.0 + 0.09 * (METRICS.len() * runs.len()) as f64;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 18))
        .margin(14)
        .x_label_area_size(36)
        .y_label_area_size(44)
        .build_cartesian_2d(0f64..groups.len() as f64, 0f64..top)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(0)
        .y_desc("rate (whiskers: Wilson 95 % interval)")
        .y_label_formatter(&|v| if *v > 1.0 + 1e-9 { String::new() } else { format!("{v:.1}") })
        .draw()?;
    let bars = METRICS.len() * runs.len();
    let slot = 0.8 / bars as f64;
    for (r, (label, summary)) in runs.iter().enumerate() {
        for (m, (name, colour)) in METRICS.iter().enumerate() {
            let fill = if r == 0 { *colour } else { lighter(*colour) };
            let k = r * METRICS.len() + m;
            let series: Vec<(f64, &Rate)> = groups
                .iter()
                .enumerate()
                .filter_map(|(g, group)| {
                    let stats = if group == "all" { Some(&summary.overall) } else { summary.families.get(group) };
                    let rate = match m {
                        0 => stats.and_then(|s| s.w.as_ref()),
                        1 => stats.map(|s| &s.b),
                        _ => stats.map(|s| &s.report_accuracy),
                    };
                    rate.filter(|r| r.n > 0).map(|r| (g as f64 + 0.1 + slot * k as f64, r))
                })
                .collect();
            let legend = if label.is_empty() { (*name).to_string() } else { format!("{name}, {label}") };
            chart
                .draw_series(
                    series
                        .iter()
                        .map(|(x, rate)| Rectangle::new([(*x, 0.0), (*x + slot * 0.9, rate.value)], fill.filled())),
                )?
                .label(legend)
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], fill.filled()));
            chart.draw_series(series.iter().map(|(x, rate)| {
                ErrorBar::new_vertical(
                    *x + slot * 0.45,
                    rate.ci95[0],
                    rate.value,
                    rate.ci95[1],
                    BLACK.stroke_width(1),
                    5,
                )
            }))?;
        }
    }
    for (g, group) in groups.iter().enumerate() {
        let (px, py) = chart.backend_coord(&(g as f64 + 0.5, 0.0));
        let offset = (group.len() as i32) * 4;
        root.draw(&Text::new(group.clone(), (px - offset, py + 10), ("sans-serif", 14)))?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}

fn lighter(c: RGBColor) -> RGBColor {
    let mix = |v: u8| ((u16::from(v) + 2 * 255) / 3) as u8;
    RGBColor(mix(c.0), mix(c.1), mix(c.2))
}
