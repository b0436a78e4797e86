//! The text description of a view, for language-only agents.

use std::fmt::Write;

use super::physics::distance_to;
use super::pose::GridPose;
use super::render::{MIN_VISIBLE_PIXELS, Rendered};
use super::scene::Scene;

/// One line per visible object, left to right: id, category, colour, centre in 0–1000 coordinates, distance and
/// visible state; then what is held.
pub fn describe(scene: &Scene, view: &Rendered, pose: GridPose, held: Option<&str>) -> String {
    let (w, h) = (f64::from(view.frame.width), f64::from(view.frame.height));
    let mut visible: Vec<(u32, String)> = Vec::new();
    for (i, c) in view.coverage.iter().enumerate() {
        if c.pixels < MIN_VISIBLE_PIXELS {
            continue;
        }
        let o = &scene.objects[i];
        let Some([x, y]) = view.view_point(i) else { continue };
        let mut state = Vec::new();
        if let Some(open) = o.is_open {
            state.push(if open { "open" } else { "closed" });
        }
        if let Some(on) = o.is_on {
            state.push(if on { "on" } else { "off" });
        }
        let state = if state.is_empty() { String::new() } else { format!(", {}", state.join(", ")) };
        let line = format!(
            "- {} ({} {}{state}) at ({:.0}, {:.0}), {:.1} m",
            o.id,
            o.colour,
            o.category.replace('_', " "),
            (f64::from(x) + 0.5) / w * 1000.0,
            (f64::from(y) + 0.5) / h * 1000.0,
            distance_to(o, [pose.x, pose.y])
        );
        visible.push((x, line));
    }
    visible.sort();
    let mut out = String::new();
    if visible.is_empty() {
        out.push_str("You see no objects.\n");
    } else {
        out.push_str("You see, from left to right:\n");
        for (_, line) in visible {
            let _ = writeln!(out, "{line}");
        }
    }
    match held.and_then(|id| scene.object(id)) {
        Some(o) => {
            let _ = writeln!(out, "You are holding {} ({} {}).", o.id, o.colour, o.category.replace('_', " "));
        }
        None => out.push_str("Your hands are empty.\n"),
    }
    out
}
