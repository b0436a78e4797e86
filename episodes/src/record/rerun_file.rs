//! The Rerun sink: one `.rrd` per episode, on a `step` timeline.
//!
//! Entity paths (stable; `rerun rrd print` in CI checks them):
//! - `camera/image` — the frame the model saw (JPEG or PNG as recorded)
//! - `camera/click` — the interaction pixel on it, labelled with the verb, green when valid, red when refused
//! - `agent/action` — the action's canonical text, with the world's reason when refused (a warning)
//! - `model/reasoning`, `model/reply` — the model's reasoning and raw reply
//! - `predicates/<atom>`, `predicates/goal` — each goal atom and the goal as a 0/1 scalar
//! - `map/rooms`, `map/walls`, `map/objects` (static), `map/agent`, `map/heading`, `map/path` — a top-down map
//!   for the built-in world, north up (Rerun's 2D y axis points down, so north is logged as −y)
//! - `episode/instruction`, `episode/summary` — the task and the result

use std::path::{Path, PathBuf};

use praxis_envs::{Action, AgentPose};
use rerun::{
    Arrows2D, Boxes2D, Color, EncodedImage, EntityPath, EntityPathPart, LineStrips2D, Points2D, RecordingStream,
    RecordingStreamBuilder, Scalars, TextLog, TextLogLevel,
};

use super::types::{EpisodeHeader, RecordedStep, Recording, RecordingSummary};
use super::{RecordError, RecordingSink};

const VALID: [u8; 3] = [40, 200, 80];
const REFUSED: [u8; 3] = [230, 50, 50];

/// Writes one episode to a Rerun `.rrd` file.
pub struct RerunRecorder {
    path: PathBuf,
    stream: Option<RecordingStream>,
    frame_size: Option<[u32; 2]>,
    atoms: Vec<String>,
    path_points: Vec<[f32; 2]>,
}

/// The layout a recording opens with: the camera with its clicks beside the top-down map, the goal's atoms as
/// plots under them, and the action and model text logs (the viewer's own heuristics left the map out).
fn layout() -> rerun::blueprint::Blueprint {
    use rerun::blueprint::{Blueprint, Horizontal, Spatial2DView, TextLogView, TimeSeriesView, Vertical};
    let camera = Spatial2DView::new("camera").with_origin("camera");
    let map = Spatial2DView::new("map").with_origin("map");
    let goal = TimeSeriesView::new("goal").with_origin("predicates");
    let actions = TextLogView::new("actions").with_origin("agent");
    let model = TextLogView::new("model").with_contents(["/model/**", "/episode/**"]);
    let top = Horizontal::new([camera.into(), map.into()]).with_column_shares([0.55, 0.45]);
    let bottom = Horizontal::new([goal.into(), actions.into(), model.into()]);
    Blueprint::new(Vertical::new([top.into(), bottom.into()]).with_row_shares([0.62, 0.38]))
}

impl RerunRecorder {
    /// Creates the file. The recording id is `recording_id` (the episode id), so reruns of an episode line up.
    pub fn create(path: &Path, recording_id: &str) -> Result<Self, RecordError> {
        // A long flush tick: the SDK's default (200 ms) makes each of hundreds of concurrent streams cut many tiny
        // chunks, which cost ~2 ms of CPU per step at 64 episodes in flight; 5 s cuts that to ~0.3 ms. The MCAP is
        // the crash-safe log; a killed run loses at most the last 5 s of its .rrd files. RERUN_FLUSH_* overrides.
        let batching = rerun::log::ChunkBatcherConfig {
            flush_tick: std::time::Duration::from_secs(5),
            ..rerun::log::ChunkBatcherConfig::DEFAULT
        };
        let stream = RecordingStreamBuilder::new("praxis")
            .recording_id(recording_id.to_string())
            .batcher_config(batching)
            .save(path)
            .map_err(|e| RecordError::Rerun { path: path.to_path_buf(), message: e.to_string() })?;
        layout()
            .send(&stream, rerun::blueprint::BlueprintActivation { make_active: true, make_default: true })
            .map_err(|e| RecordError::Rerun { path: path.to_path_buf(), message: format!("the layout: {e}") })?;
        Ok(Self {
            path: path.to_path_buf(),
            stream: Some(stream),
            frame_size: None,
            atoms: Vec::new(),
            path_points: Vec::new(),
        })
    }

    fn stream(&self) -> Result<&RecordingStream, RecordError> {
        self.stream
            .as_ref()
            .ok_or_else(|| RecordError::Rerun { path: self.path.clone(), message: "already finished".into() })
    }

    fn err(&self, e: impl std::fmt::Display) -> RecordError {
        RecordError::Rerun { path: self.path.clone(), message: e.to_string() }
    }

    fn log(&self, entity: impl Into<EntityPath>, what: &impl rerun::AsComponents) -> Result<(), RecordError> {
        self.stream()?.log(entity, what).map_err(|e| self.err(e))
    }

    fn log_static(&self, entity: impl Into<EntityPath>, what: &impl rerun::AsComponents) -> Result<(), RecordError> {
        self.stream()?.log_static(entity, what).map_err(|e| self.err(e))
    }

    fn at_step(&self, step: u32) -> Result<(), RecordError> {
        self.stream()?.set_time_sequence("step", i64::from(step));
        Ok(())
    }

    fn frame(&self, bytes: &[u8], format: &str) -> Result<(), RecordError> {
        if bytes.is_empty() {
            return Ok(());
        }
        let media = if format == "png" { "image/png" } else { "image/jpeg" };
        self.log("camera/image", &EncodedImage::from_file_contents(bytes.to_vec()).with_media_type(media))
    }

    fn predicates(&self, atoms: &[(String, bool)], goal: Option<bool>) -> Result<(), RecordError> {
        for (name, value) in atoms {
            let entity = EntityPath::new(vec![EntityPathPart::from("predicates"), EntityPathPart::from(name.as_str())]);
            self.log(entity, &Scalars::new([f64::from(u8::from(*value))]))?;
        }
        if let Some(g) = goal {
            self.log("predicates/goal", &Scalars::new([f64::from(u8::from(g))]))?;
        }
        Ok(())
    }

    fn agent(&mut self, pose: Option<AgentPose>) -> Result<(), RecordError> {
        let Some(p) = pose else { return Ok(()) };
        let at = map_point(p.x, p.y);
        self.path_points.push(at);
        let yaw = p.yaw_deg.to_radians();
        let heading = [0.6 * yaw.cos() as f32, -0.6 * yaw.sin() as f32];
        self.log("map/agent", &Points2D::new([at]).with_radii([0.15]).with_colors([Color::from_rgb(255, 200, 0)]))?;
        self.log("map/heading", &Arrows2D::from_vectors([heading]).with_origins([at]))?;
        self.log("map/path", &LineStrips2D::new([self.path_points.clone()]).with_colors([Color::from_rgb(255, 200, 0)]))
    }

    fn map(&self, header: &EpisodeHeader) -> Result<(), RecordError> {
        let scene = &header.episode.scene;
        let mins: Vec<[f32; 2]> = scene.rooms.iter().map(|r| map_point(r.min[0], r.max[1])).collect();
        let sizes: Vec<[f32; 2]> =
            scene.rooms.iter().map(|r| [(r.max[0] - r.min[0]) as f32, (r.max[1] - r.min[1]) as f32]).collect();
        let colours: Vec<Color> =
            scene.rooms.iter().map(|r| Color::from_rgb(r.floor[0], r.floor[1], r.floor[2])).collect();
        let names: Vec<String> = scene.rooms.iter().map(|r| r.name.clone()).collect();
        self.log_static(
            "map/rooms",
            &Boxes2D::from_mins_and_sizes(mins, sizes).with_colors(colours).with_labels(names),
        )?;
        let walls: Vec<Vec<[f32; 2]>> =
            scene.walls.iter().map(|w| vec![map_point(w.a[0], w.a[1]), map_point(w.b[0], w.b[1])]).collect();
        self.log_static("map/walls", &LineStrips2D::new(walls).with_colors([Color::from_rgb(60, 60, 60)]))?;
        let objects: Vec<[f32; 2]> = scene.objects.iter().map(|o| map_point(o.position[0], o.position[1])).collect();
        let labels: Vec<String> = scene.objects.iter().map(|o| o.id.clone()).collect();
        let mentioned: Vec<Color> = scene
            .objects
            .iter()
            .map(|o| {
                if header.episode.instruction.contains(&o.category) {
                    Color::from_rgb(0, 120, 255)
                } else {
                    Color::from_rgb(150, 150, 150)
                }
            })
            .collect();
        self.log_static(
            "map/objects",
            &Points2D::new(objects).with_labels(labels).with_colors(mentioned).with_radii([0.12]),
        )
    }
}

/// World metres (x east, y north) to the map's 2D space (north up in Rerun's y-down view).
fn map_point(x: f64, y: f64) -> [f32; 2] {
    [x as f32, -(y as f32)]
}

impl RecordingSink for RerunRecorder {
    fn header(&mut self, header: &EpisodeHeader, frame: &[u8], format: &str) -> Result<(), RecordError> {
        self.frame_size = header.frame_size;
        self.atoms = header.predicates.iter().map(|(n, _)| n.clone()).collect();
        self.map(header)?;
        self.at_step(0)?;
        let e = &header.episode;
        self.log(
            "episode/instruction",
            &TextLog::new(format!("{} ({}, seed {}): {}", e.id, e.family.code(), header.seed, e.instruction)),
        )?;
        self.frame(frame, format)?;
        self.predicates(&header.predicates, header.goal)?;
        self.agent(header.agent)
    }

    fn step(&mut self, step: &RecordedStep, frame: &[u8], format: &str) -> Result<(), RecordError> {
        self.at_step(step.step)?;
        self.frame(frame, format)?;
        let level = if step.valid { TextLogLevel::INFO } else { TextLogLevel::WARN };
        let text = match (&step.action, &step.reason) {
            _ if step.skill.is_some() => {
                let s = step.skill.as_ref().map(|s| format!("{} — {}", s.name, s.feedback)).unwrap_or_default();
                format!("{} {s}", step.action.as_ref().map(ToString::to_string).unwrap_or_default())
            }
            (Some(a), None) => a.to_string(),
            (Some(a), Some(r)) => format!("{a} — refused: {r}"),
            (None, _) => "(unusable reply)".to_string(),
        };
        self.log("agent/action", &TextLog::new(text).with_level(level))?;
        if let (Some(Action::InteractPixel { verb, x, y }), Some([w, h])) = (&step.action, self.frame_size) {
            // The centre of the pixel the world resolved the click to.
            let (px, py) = praxis_envs::observation::pixel_of_normalised(w, h, *x, *y);
            let px = [px as f32 + 0.5, py as f32 + 0.5];
            let [r, g, b] = if step.valid { VALID } else { REFUSED };
            let point = Points2D::new([px])
                .with_labels([verb.as_str()])
                .with_colors([Color::from_rgb(r, g, b)])
                .with_radii([6.0])
                .with_show_labels(true);
            self.log("camera/click", &point)?;
        } else {
            self.stream()?.log("camera/click", &rerun::Clear::flat()).map_err(|e| self.err(e))?;
        }
        if let Some(s) = &step.skill {
            let moves: Vec<String> =
                s.moves.iter().map(|(m, ok)| if *ok { m.clone() } else { format!("{m} (refused)") }).collect();
            let text = if moves.is_empty() { "(no moves)".to_string() } else { moves.join("\n") };
            self.log("agent/skill_moves", &TextLog::new(text))?;
        }
        if let Some(m) = &step.model {
            if let Some(r) = &m.reasoning {
                self.log("model/reasoning", &TextLog::new(r.as_str()))?;
            }
            match (&m.raw_reply, &m.reply_error) {
                (Some(raw), None) => self.log("model/reply", &TextLog::new(raw.as_str()))?,
                (raw, Some(why)) => self.log(
                    "model/reply",
                    &TextLog::new(format!("{why}: {}", raw.as_deref().unwrap_or(""))).with_level(TextLogLevel::WARN),
                )?,
                (None, None) => {}
            }
        }
        self.predicates(&step.predicates, step.goal)?;
        self.agent(step.agent)
    }

    fn finish(&mut self, summary: &RecordingSummary) -> Result<(), RecordError> {
        let text = format!(
            "W {} B {} {} SPL-B {:.3}{}",
            summary.w.map_or("n/a".to_string(), |w| w.to_string()),
            summary.b,
            summary.outcome,
            summary.spl_b,
            summary.error.as_ref().map_or(String::new(), |e| format!(" (error: {e})"))
        );
        self.log("episode/summary", &TextLog::new(text))?;
        if let Some(stream) = self.stream.take() {
            stream.flush_blocking().map_err(|e| self.err(e))?;
        }
        Ok(())
    }
}

/// Writes a recording read back from MCAP as a Rerun `.rrd` (what `praxis replay EPISODE.mcap -o x.rrd` does).
pub fn write_rrd(recording: &Recording, path: &Path) -> Result<(), RecordError> {
    let mut sink = RerunRecorder::create(path, &recording.header.episode.id)?;
    let format = |bytes: &[u8]| if bytes.starts_with(b"\x89PNG") { "png" } else { "jpeg" };
    let first = recording.frames.first().map_or(&[][..], Vec::as_slice);
    sink.header(&recording.header, first, format(first))?;
    for (i, step) in recording.steps.iter().enumerate() {
        let frame = recording.frames.get(i + 1).map_or(&[][..], Vec::as_slice);
        sink.step(step, frame, format(frame))?;
    }
    let summary = recording.summary.clone().unwrap_or_else(|| RecordingSummary {
        w: None,
        b: false,
        outcome: "cut off".into(),
        spl_b: 0.0,
        error: Some("the recording ends before the episode did".into()),
    });
    sink.finish(&summary)
}
