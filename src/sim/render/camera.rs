//! The pinhole camera and how it is mounted on the agent's [`Pose`].
//!
//! Camera space is right-handed with x to the right, y down and z forward
//! along the optical axis; depth is the planar z (not the ray length), the
//! convention of Habitat's depth sensor.

use glam::Vec3;
use serde::{Deserialize, Serialize};

pub use crate::sim::pose::Pose;

/// Intrinsics and mounting of the agent's camera. `Default` is the HM3D
/// ObjectNav setting of docs/simulator.md; every field can be set from TOML.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Camera {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Horizontal field of view, degrees; pixels are square.
    pub hfov_deg: f32,
    /// Height of the optical centre above the floor under the agent, metres.
    pub height_m: f32,
    /// Fixed mounting pitch added to the pose's pitch, degrees (positive looks up).
    pub pitch_deg: f32,
    /// Near clipping distance (planar), metres: closer surfaces are not drawn.
    pub near: f32,
    /// Far distance (planar), metres: triangles wholly beyond it are skipped.
    pub far: f32,
    /// Closest depth the simulated depth sensor reads, metres (positive, so
    /// 0 can mean "no reading"); nearer surfaces read 0. The renderer's own
    /// depth stays raw.
    pub depth_min: f32,
    /// Farthest depth the sensor reads, metres; farther surfaces read 0.
    pub depth_max: f32,
    /// The depth image, instance ids and the simulated detector work at
    /// `width / N` x `height / N`; the colour image (what decisions show) is
    /// full size. Mapping and detection need far fewer pixels than a VLM's
    /// views, and they are most of a step's cost (docs/benchmarks.md
    /// `## collect`). 1 keeps every sensor at full size.
    pub sensor_downscale: u32,
}

impl Default for Camera {
    fn default() -> Self {
        Camera {
            width: 640,
            height: 480,
            hfov_deg: 79.0,
            height_m: 0.88,
            pitch_deg: 0.0,
            near: 0.05,
            far: 100.0,
            depth_min: 0.5,
            depth_max: 5.0,
            sensor_downscale: 2,
        }
    }
}

impl Camera {
    /// Check the fields so a bad TOML file fails with a message instead of a
    /// degenerate picture.
    pub fn validate(&self) -> Result<(), String> {
        if self.width == 0 || self.height == 0 || self.width > 8192 || self.height > 8192 {
            return Err(format!(
                "camera width/height must be 1..=8192, got {}x{}",
                self.width, self.height
            ));
        }
        if !(self.hfov_deg > 1.0 && self.hfov_deg < 179.0) {
            return Err(format!("camera hfov_deg must be in (1, 179), got {}", self.hfov_deg));
        }
        if !(self.near > 0.0 && self.far > self.near) {
            return Err(format!(
                "camera needs 0 < near < far, got near {} far {}",
                self.near, self.far
            ));
        }
        if !(self.depth_min.is_finite() && self.depth_min > 0.0 && self.depth_max > self.depth_min) {
            return Err(format!(
                "camera needs 0 < depth_min < depth_max (0 means no reading), got depth_min {} depth_max {}",
                self.depth_min, self.depth_max
            ));
        }
        let n = self.sensor_downscale;
        if !(1..=8).contains(&n) || !self.width.is_multiple_of(n) || !self.height.is_multiple_of(n) {
            return Err(format!(
                "camera sensor_downscale must be in 1..=8 and divide width and height, got {n} for {}x{}",
                self.width, self.height
            ));
        }
        if !self.height_m.is_finite() || !self.pitch_deg.is_finite() {
            return Err("camera height_m and pitch_deg must be finite".into());
        }
        Ok(())
    }

    /// Focal length in pixels (the same for both axes).
    pub fn focal_px(&self) -> f32 {
        self.width as f32 * 0.5 / (self.hfov_deg.to_radians() * 0.5).tan()
    }

    /// Vertical field of view implied by the aspect ratio, degrees.
    pub fn vfov_deg(&self) -> f32 {
        (2.0 * (self.height as f32 * 0.5 / self.focal_px()).atan()).to_degrees()
    }

    /// The camera's position and axes in the world for a pose.
    pub fn frame(&self, pose: &Pose) -> CameraFrame {
        CameraFrame::looking(
            Vec3::new(pose.x, pose.y, pose.z + self.height_m),
            pose.yaw,
            pose.pitch + self.pitch_deg.to_radians(),
        )
    }

    /// The camera the depth image and the detector use: the same field of
    /// view and mount at `1 / sensor_downscale` of the size.
    pub fn sensor(&self) -> Camera {
        let n = self.sensor_downscale.max(1);
        Camera {
            width: self.width / n,
            height: self.height / n,
            sensor_downscale: 1,
            ..self.clone()
        }
    }

    /// The ray through the centre of pixel `(col, row)`: origin and a direction
    /// scaled so that its forward component is 1, so a hit at parameter `t`
    /// has planar depth `t`.
    pub fn pixel_ray(&self, pose: &Pose, col: u32, row: u32) -> (Vec3, Vec3) {
        let fr = self.frame(pose);
        let f = self.focal_px();
        let u = (col as f32 + 0.5 - self.width as f32 * 0.5) / f;
        let v = (row as f32 + 0.5 - self.height as f32 * 0.5) / f;
        (fr.eye, fr.forward + fr.right * u + fr.down * v)
    }

    /// Project a world point into the image: `(col, row, planar depth)` in
    /// continuous pixel coordinates (pixel centres at `.5`), or `None` when it
    /// is behind the near plane. The point may fall outside the image.
    pub fn project(&self, pose: &Pose, world: Vec3) -> Option<(f32, f32, f32)> {
        let c = self.frame(pose).to_camera(world);
        if c.z < self.near {
            return None;
        }
        let f = self.focal_px();
        Some((
            self.width as f32 * 0.5 + f * c.x / c.z,
            self.height as f32 * 0.5 + f * c.y / c.z,
            c.z,
        ))
    }
}

/// The camera's optical centre and unit axes in world coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraFrame {
    pub eye: Vec3,
    pub right: Vec3,
    pub down: Vec3,
    pub forward: Vec3,
}

impl CameraFrame {
    /// The frame of a camera at `eye` with heading `yaw` (counter-clockwise
    /// from +x) and `pitch` (positive looks up), both radians: the pose an
    /// observation reports, so a view can be drawn again from it exactly.
    pub fn looking(eye: Vec3, yaw: f32, pitch: f32) -> CameraFrame {
        let (sy, cy) = yaw.sin_cos();
        let (sp, cp) = pitch.sin_cos();
        CameraFrame {
            eye,
            right: Vec3::new(sy, -cy, 0.0),
            down: Vec3::new(cy * sp, sy * sp, -cp),
            forward: Vec3::new(cy * cp, sy * cp, sp),
        }
    }

    /// World point to camera space (x right, y down, z forward).
    #[inline]
    pub fn to_camera(&self, p: Vec3) -> Vec3 {
        let d = p - self.eye;
        Vec3::new(d.dot(self.right), d.dot(self.down), d.dot(self.forward))
    }

    /// World direction to camera space.
    #[inline]
    pub fn dir_to_camera(&self, d: Vec3) -> Vec3 {
        Vec3::new(d.dot(self.right), d.dot(self.down), d.dot(self.forward))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn render_axes_are_orthonormal_and_right_handed() {
        let cam = Camera {
            pitch_deg: 20.0,
            ..Camera::default()
        };
        let pose = Pose {
            x: 1.0,
            y: 2.0,
            floor: 0,
            z: 0.0,
            yaw: 0.7,
            pitch: 0.3,
        };
        let f = cam.frame(&pose);
        for (a, b) in [(f.right, f.down), (f.down, f.forward), (f.right, f.forward)] {
            assert!(a.dot(b).abs() < 1e-6);
        }
        // x right, y down, z forward is right-handed: right x down = forward
        assert!((f.right.cross(f.down) - f.forward).length() < 1e-5);
    }

    #[test]
    fn render_projecting_a_pixel_ray_lands_on_its_pixel() {
        let cam = Camera::default();
        let pose = Pose {
            x: 0.0,
            y: 0.0,
            floor: 0,
            z: 0.0,
            yaw: 1.0,
            pitch: -0.2,
        };
        let (o, d) = cam.pixel_ray(&pose, 100, 400);
        let (c, r, z) = cam.project(&pose, o + d * 3.0).unwrap();
        assert!((c - 100.5).abs() < 1e-3 && (r - 400.5).abs() < 1e-3 && (z - 3.0).abs() < 1e-4);
    }
}
