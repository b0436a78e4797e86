//! `praxis render`: an episode's first view as PNG plus its text description, for a person to look at.

use std::path::Path;
use std::process::ExitCode;

use anyhow::{Context, Result};
use praxis_envs::Env;
use praxis_episodes::{episode_seed, read_pack};
use praxis_house::{HouseConfig, HouseWorld};

pub fn run(pack: &Path, id: &str, out: &Path) -> Result<ExitCode> {
    let loaded = read_pack(pack)?;
    let episode = loaded
        .episodes
        .iter()
        .find(|e| e.id == id)
        .with_context(|| format!("no episode {id:?} in {}", pack.display()))?;
    let mut world = HouseWorld::new(HouseConfig::default());
    let obs = world.reset(&episode.task(), episode_seed(&loaded.manifest.name, id))?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let png = out.join(format!("{id}.png"));
    std::fs::write(&png, obs.frame.to_png()?).with_context(|| format!("writing {}", png.display()))?;
    println!("{}\n{}\nwrote {}", episode.instruction, obs.text.unwrap_or_default(), png.display());
    Ok(ExitCode::SUCCESS)
}
