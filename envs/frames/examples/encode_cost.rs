#![allow(clippy::unwrap_used)] // a measuring script: any failure should stop it loudly
//! Times JPEG encoding of the house world's 640x480 frames as the model path encodes them, and (with the
//! `turbojpeg` feature) libjpeg-turbo on the same frames, interleaved pass by pass:
//! `cargo run --release -p praxis-frames --features turbojpeg --example encode_cost [OUT.jpg]`.

use praxis_envs::Frame;
use praxis_frames::{encode_jpeg, jpeg_encoder_name};
use praxis_house::render::{RenderConfig, render};
use praxis_house::{GridPose, generate_scene};

/// Passes over the frames (`PASSES` in the environment overrides: 1 under callgrind).
fn passes() -> usize {
    std::env::var("PASSES").ok().and_then(|p| p.parse().ok()).unwrap_or(15)
}

fn main() {
    let config = RenderConfig::default();
    let frames: Vec<_> = (0..20)
        .flat_map(|seed| {
            let scene = generate_scene(seed, None);
            (0..12)
                .map(|yaw| {
                    render(&scene, &GridPose { x: scene.agent.x, y: scene.agent.y, yaw, tilt: 0 }, None, &config).frame
                })
                .collect::<Vec<_>>()
        })
        .collect();
    if let Some(path) = std::env::args().nth(1) {
        std::fs::write(path, encode_jpeg(&frames[0], 85).unwrap().bytes).unwrap();
    }
    let mut ours = Vec::new();
    let mut theirs = Vec::new();
    let mut bytes = 0;
    for _ in 0..passes() {
        ours.push(per_frame_us(&frames, |f| bytes += encode_jpeg(f, 85).unwrap().bytes.len()));
        #[cfg(feature = "turbojpeg")]
        theirs.push(per_frame_us(&frames, |f| std::hint::black_box(libjpeg_turbo(f)).truncate(0)));
    }
    // Under callgrind (NO_CPU_CLOCK) only the house frames count.
    if std::env::var_os("NO_CPU_CLOCK").is_none() {
        smooth_frame();
    }
    let n = frames.len();
    println!(
        "{n} frames of 640x480, {} bytes on average, {} passes; CPU us per frame:",
        bytes / n / passes(),
        passes()
    );
    report(jpeg_encoder_name(), &mut ours);
    if !theirs.is_empty() {
        report("libjpeg-turbo 3 (turbojpeg crate)", &mut theirs);
        println!("ratio of medians: {:.2}", median(&ours) / median(&theirs));
    }
}

/// A smooth-shaded frame (as MuJoCo's are), where no block is one colour: what it costs without `turbojpeg`, and
/// that with it libjpeg-turbo takes such a frame.
fn smooth_frame() {
    let smooth = Frame::new(
        640,
        480,
        (0..640 * 480)
            .flat_map(|i| {
                let (x, y) = ((i % 640) as f32, (i / 640) as f32);
                let shade = 0.5 + 0.25 * (x / 37.0).sin() * (y / 53.0).cos();
                [(200.0 * shade) as u8, (120.0 * shade + y / 8.0) as u8, (60.0 + x / 6.0) as u8]
            })
            .collect(),
    );
    let frames = vec![smooth; 5];
    let ours = per_frame_us(&frames, |f| drop(encode_jpeg(f, 85).unwrap()));
    #[cfg(feature = "turbojpeg")]
    println!(
        "smooth 640x480 frame: {ours:.0} us, {:.0} us libjpeg-turbo",
        per_frame_us(&frames, |f| drop(libjpeg_turbo(f)))
    );
    #[cfg(not(feature = "turbojpeg"))]
    println!("smooth 640x480 frame: {ours:.0} us");
}

fn report(name: &str, us: &mut [f64]) {
    us.sort_by(f64::total_cmp);
    println!("  {name}: median {:.0}, min {:.0}, max {:.0}", median(us), us[0], us[us.len() - 1]);
}

fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn per_frame_us(frames: &[Frame], mut encode: impl FnMut(&Frame)) -> f64 {
    let start = thread_cpu_ns();
    frames.iter().for_each(&mut encode);
    (thread_cpu_ns() - start) as f64 / 1e3 / frames.len() as f64
}

#[cfg(feature = "turbojpeg")]
fn libjpeg_turbo(frame: &Frame) -> Vec<u8> {
    praxis_frames::encode_with_libjpeg_turbo(frame, 85).unwrap().bytes
}

/// This thread's CPU time (0 with `NO_CPU_CLOCK` set: rustix's vDSO lookup fails under valgrind, where
/// instruction counts are the measure anyway).
fn thread_cpu_ns() -> u64 {
    if std::env::var_os("NO_CPU_CLOCK").is_some() {
        return 0;
    }
    let t = rustix::time::clock_gettime(rustix::time::ClockId::ThreadCPUTime);
    t.tv_sec as u64 * 1_000_000_000 + t.tv_nsec as u64
}
