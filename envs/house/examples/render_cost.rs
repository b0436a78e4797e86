#![allow(clippy::unwrap_used)] // a measuring script: any failure should stop it loudly
//! Times rendering at several resolutions to split per-face from per-pixel cost:
//! `cargo run --release -p praxis-envs --example render_cost`.
use std::time::Instant;

use praxis_house::generate_scene;
use praxis_house::render::{RenderConfig, render, render_into};

fn main() {
    let scenes: Vec<_> = (0..20).map(|s| generate_scene(s, None)).collect();
    for (w, h) in [(64, 48), (320, 240), (640, 480)] {
        let config = RenderConfig { width: w, height: h, ..RenderConfig::default() };
        let pose = |scene: &praxis_house::Scene, yaw| praxis_house::GridPose {
            x: scene.agent.x,
            y: scene.agent.y,
            yaw,
            tilt: 0,
        };
        let mut view = render(&scenes[0], &pose(&scenes[0], 0), None, &config);
        let t = Instant::now();
        let mut n = 0;
        for scene in &scenes {
            for yaw in 0..12 {
                render_into(&mut view, scene, &pose(scene, yaw), None, &config);
                std::hint::black_box(&view);
                n += 1;
            }
        }
        println!("{w}x{h}: {:.0} us per frame (buffers reused)", t.elapsed().as_secs_f64() * 1e6 / n as f64);
        // As a run with many episodes in flight renders: each frame into another view's buffers, cold in cache.
        let mut views: Vec<_> = (0..64).map(|_| render(&scenes[0], &pose(&scenes[0], 0), None, &config)).collect();
        let t = Instant::now();
        let mut n = 0;
        for scene in &scenes {
            for yaw in 0..12 {
                let view = &mut views[n % 64];
                render_into(view, scene, &pose(scene, yaw), None, &config);
                std::hint::black_box(&view);
                n += 1;
            }
        }
        println!("{w}x{h}: {:.0} us per frame (64 views in turn)", t.elapsed().as_secs_f64() * 1e6 / n as f64);
    }
    use praxis_envs::{Action, Direction, Env, Task};
    let mut world = praxis_house::HouseWorld::new(Default::default());
    let (mut t_step, mut t_state, mut n) = (0.0, 0.0, 0);
    for scene in &scenes {
        let task = Task { id: "t".into(), instruction: String::new(), scene: serde_json::to_value(scene).unwrap() };
        world.reset(&task, 0).unwrap();
        for _ in 0..12 {
            let t = Instant::now();
            std::hint::black_box(world.step(&Action::Navigate { direction: Direction::TurnLeft, steps: 1 }).unwrap());
            t_step += t.elapsed().as_secs_f64();
            let t = Instant::now();
            std::hint::black_box(world.world_state().unwrap());
            t_state += t.elapsed().as_secs_f64();
            n += 1;
        }
    }
    println!("world step {:.0} us, world_state {:.0} us", t_step * 1e6 / n as f64, t_state * 1e6 / n as f64);
}
