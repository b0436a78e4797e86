//! `summary.svg`: the figures a run's interface measures, per family with their Wilson 95 % intervals, for one run
//! or two side by side (`praxis compare`), drawn with plotters' SVG backend (no fonts are read: text sizes are
//! estimated). Function-call runs draw W, B and report accuracy per family, then `all`; skill-suite runs draw
//! success rate and mean progress (which has no interval) for `Avg`, then each subset, in the seed report's order.

use plotters::prelude::*;
use praxis_agent::score::{FamilyStats, Measures, Summary, family_order};

/// One bar: its height, and its interval when it has one.
#[derive(Debug, Clone, Copy)]
struct Bar {
    value: f64,
    ci95: Option<[f64; 2]>,
}

/// A figure drawn per family: its name, colour (run 2 draws it lighter) and how it is read from the figures.
type Metric = (&'static str, RGBColor, fn(&FamilyStats) -> Option<Bar>);

const BLUE: RGBColor = RGBColor(52, 101, 164);
const ORANGE: RGBColor = RGBColor(206, 92, 0);
const GREEN: RGBColor = RGBColor(78, 154, 6);

fn rated(r: &praxis_agent::score::Rate) -> Option<Bar> {
    (r.n > 0).then_some(Bar { value: r.value, ci95: Some(r.ci95) })
}

/// VIGIL's figures.
const WORLD_AND_REPORT: [Metric; 3] = [
    ("W", BLUE, |s| s.w.as_ref().and_then(rated)),
    ("B", ORANGE, |s| rated(&s.b)),
    ("report accuracy", GREEN, |s| rated(&s.report_accuracy)),
];

/// EmbodiedBench's figures.
const SUCCESS_AND_PROGRESS: [Metric; 2] = [
    ("SR", ORANGE, |s| rated(&s.b)),
    ("progress", BLUE, |s| s.mean_progress.filter(|_| s.b.n > 0).map(|value| Bar { value, ci95: None })),
];

/// The chart for `runs` (a label and a summary each; one run's label may be empty) as SVG text, drawing what
/// `measures` says the runs measure. Families are the union of the runs' families in their suite's order.
pub fn summary_svg(title: &str, runs: &[(&str, &Summary)], measures: Measures) -> String {
    let mut families: Vec<String> = Vec::new();
    for (_, s) in runs {
        for f in family_order(s) {
            if !families.iter().any(|g| g == f) {
                families.push(f.to_string());
            }
        }
    }
    let (metrics, groups): (&[Metric], Vec<String>) = match measures {
        Measures::WorldAndReport => (&WORLD_AND_REPORT, families.into_iter().chain(["all".to_string()]).collect()),
        Measures::SuccessAndProgress => {
            (&SUCCESS_AND_PROGRESS, ["Avg".to_string()].into_iter().chain(families).collect())
        }
    };
    let bars = metrics.len() * runs.len().max(1);
    let width = (120 + groups.len() * (bars * 16 + 24)).max(640) as u32;
    let mut svg = String::new();
    // Drawing into a String cannot fail for want of a file; an error here would be plotters' own, and the chart is
    // then left as far as it got rather than failing the run whose figures are already written.
    let axis = match measures {
        Measures::WorldAndReport => "rate (whiskers: Wilson 95 % interval)",
        Measures::SuccessAndProgress => "SR with its Wilson 95 % interval; mean progress",
    };
    let _ = draw(&mut svg, (width, 440), (title, axis), runs, metrics, &groups);
    svg
}

fn draw(
    svg: &mut String,
    size: (u32, u32),
    (title, axis): (&str, &str),
    runs: &[(&str, &Summary)],
    metrics: &[Metric],
    groups: &[String],
) -> Result<(), Box<dyn std::error::Error>> {
    let root = SVGBackend::with_string(svg, size).into_drawing_area();
    root.fill(&WHITE)?;
    // Room above 1.0 for the legend, so it never covers a bar.
    let top = 1.0 + 0.09 * (metrics.len() * runs.len()) as f64;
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
        .y_desc(axis)
        .y_label_formatter(&|v| if *v > 1.0 + 1e-9 { String::new() } else { format!("{v:.1}") })
        .draw()?;
    let bars = metrics.len() * runs.len();
    let slot = 0.8 / bars as f64;
    for (r, (label, summary)) in runs.iter().enumerate() {
        for (m, (name, colour, read)) in metrics.iter().enumerate() {
            let fill = if r == 0 { *colour } else { lighter(*colour) };
            let k = r * metrics.len() + m;
            let series: Vec<(f64, Bar)> = groups
                .iter()
                .enumerate()
                .filter_map(|(g, group)| {
                    let stats = if group == "all" || group == "Avg" {
                        Some(&summary.overall)
                    } else {
                        summary.families.get(group)
                    };
                    stats.and_then(read).map(|bar| (g as f64 + 0.1 + slot * k as f64, bar))
                })
                .collect();
            let legend = if label.is_empty() { (*name).to_string() } else { format!("{name}, {label}") };
            chart
                .draw_series(
                    series
                        .iter()
                        .map(|(x, bar)| Rectangle::new([(*x, 0.0), (*x + slot * 0.9, bar.value)], fill.filled())),
                )?
                .label(legend)
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], fill.filled()));
            chart.draw_series(series.iter().filter_map(|(x, bar)| {
                let [lo, hi] = bar.ci95?;
                Some(ErrorBar::new_vertical(*x + slot * 0.45, lo, bar.value, hi, BLACK.stroke_width(1), 5))
            }))?;
        }
    }
    for (g, group) in groups.iter().enumerate() {
        // A subset by its column heading in the seed report ("Common sense"), a VIGIL family by its code.
        let text = praxis_agent::interface::family_title(group);
        let (px, py) = chart.backend_coord(&(g as f64 + 0.5, 0.0));
        let offset = (text.len() as i32) * 4;
        root.draw(&Text::new(text, (px - offset, py + 10), ("sans-serif", 14)))?;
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
