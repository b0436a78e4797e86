//! The agent's pose on the grid: what the world moves, the renderer draws from and the describer measures from,
//! in a module of its own so that none of the three depends on another for it.

/// The agent's pose on the grid: position, heading and tilt in 30° steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridPose {
    /// East, metres.
    pub x: f64,
    /// North, metres.
    pub y: f64,
    /// Heading, 30° steps counter-clockwise from east, 0..12.
    pub yaw: u32,
    /// Tilt, 30° steps, positive down, -1..=2.
    pub tilt: i32,
}
