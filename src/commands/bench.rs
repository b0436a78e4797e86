//! `praxis bench`: render + step cost of the built-in world (build with --release for meaningful figures).

use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Result;
use praxis_envs::house::{HouseConfig, HouseWorld};
use praxis_envs::{Action, Direction, Env};
use praxis_episodes::read_pack;

pub fn run(steps: usize, pack: &Path) -> Result<ExitCode> {
    let loaded = read_pack(pack)?;
    let mut world = HouseWorld::new(HouseConfig::default());
    let mut times_us: Vec<f64> = Vec::with_capacity(steps);
    let mut done = 0;
    let mut episode = 0;
    while done < steps {
        let e = &loaded.episodes[episode % loaded.episodes.len()];
        episode += 1;
        world.reset(&e.task(), 0)?;
        // Turns always change the view, so every timed step renders a new frame (the worst case a model sees).
        for i in 0..24 {
            let action = if i % 4 == 3 {
                Action::Navigate { direction: Direction::Forward, steps: 1 }
            } else {
                Action::Navigate { direction: Direction::TurnLeft, steps: 1 }
            };
            let t = Instant::now();
            let step = world.step(&action)?;
            let _state = world.world_state()?;
            times_us.push(t.elapsed().as_secs_f64() * 1e6);
            std::hint::black_box(step.observation);
            done += 1;
            if done >= steps {
                break;
            }
        }
    }
    times_us.sort_by(f64::total_cmp);
    let pct = |p: f64| times_us[((times_us.len() as f64 - 1.0) * p) as usize];
    println!(
        "house world step + world_state (render 640x480, id buffer, text), {} steps: median {:.0} us, p90 {:.0} us, p99 {:.0} us ({}build)",
        times_us.len(),
        pct(0.5),
        pct(0.9),
        pct(0.99),
        if cfg!(debug_assertions) { "debug " } else { "release " }
    );
    Ok(ExitCode::SUCCESS)
}
