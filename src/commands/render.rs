//! `praxis render`: an episode's first view as PNG plus its text description, for a person to look at.

use std::path::Path;
use std::process::ExitCode;

use anyhow::{Context, Result};
use praxis_envs::Env;
use praxis_episodes::{episode_seed, read_pack};
use praxis_house::{HouseConfig, HouseWorld};

/// Writes `OUT/ID.png` (labels on) or `OUT/ID-nolabels.png` (off), so both can sit side by side.
pub fn run(pack: &Path, id: &str, out: &Path, labels: bool) -> Result<ExitCode> {
    let loaded = read_pack(pack)?;
    let episode = loaded
        .episodes
        .iter()
        .find(|e| e.id == id)
        .with_context(|| format!("no episode {id:?} in {}", pack.display()))?;
    let mut config = HouseConfig::default();
    config.render.labels = labels;
    let mut world = HouseWorld::new(config);
    let obs = world.reset(&episode.task(), episode_seed(&loaded.manifest.name, id))?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let png = out.join(if labels { format!("{id}.png") } else { format!("{id}-nolabels.png") });
    std::fs::write(&png, obs.frame.to_png()?).with_context(|| format!("writing {}", png.display()))?;
    println!("{}\n{}\nwrote {}", episode.instruction, obs.text.unwrap_or_default(), png.display());
    Ok(ExitCode::SUCCESS)
}
