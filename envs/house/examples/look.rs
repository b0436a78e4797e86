//! Renders a generated scene from a few poses to PNG files: `cargo run -p praxis-envs --example look -- SEED DIR`.
use praxis_envs::{Action, Direction, Env, Task};
use praxis_house::{HouseConfig, HouseWorld, generate_scene};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let seed: u64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(1);
    let dir = std::path::PathBuf::from(args.next().unwrap_or_else(|| "target/look".into()));
    std::fs::create_dir_all(&dir)?;
    let scene = generate_scene(seed, None);
    let task = Task { id: format!("look-{seed}"), instruction: String::new(), scene: serde_json::to_value(&scene)? };
    let mut world = HouseWorld::new(HouseConfig::default());
    let obs = world.reset(&task, seed)?;
    std::fs::write(dir.join("view-0.png"), obs.frame.to_png()?)?;
    println!("{}", obs.text.unwrap_or_default());
    for i in 1..4 {
        let step = world.step(&Action::Navigate { direction: Direction::TurnLeft, steps: 3 })?;
        std::fs::write(dir.join(format!("view-{i}.png")), step.observation.frame.to_png()?)?;
        println!("{}", step.observation.text.unwrap_or_default());
    }
    Ok(())
}
