//! The camera (orbit, pan, zoom), the scene's up axis, and the f64 → f32
//! scene of one frame: the original skeleton and the recovered one, tinted
//! by each marker's error.

use glam::{DVec3, Mat4, Vec3};

use crate::render::{Scene, Uniforms};

/// Which world axis points up.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum UpAxis {
    Y,
    Z,
}

impl UpAxis {
    #[must_use]
    pub fn vector(self) -> Vec3 {
        match self {
            Self::Y => Vec3::Y,
            Self::Z => Vec3::Z,
        }
    }

    /// Two horizontal axes (right-handed with up).
    #[must_use]
    pub fn horizontal(self) -> (Vec3, Vec3) {
        match self {
            Self::Y => (Vec3::X, -Vec3::Z),
            Self::Z => (Vec3::X, Vec3::Y),
        }
    }

    #[must_use]
    pub fn index(self) -> usize {
        match self {
            Self::Y => 1,
            Self::Z => 2,
        }
    }

    /// The up axis a motion suggests ([`mokey_core::axes::Up::detect`]).
    #[must_use]
    pub fn detect(positions: &[DVec3], nodes: usize, frames: usize) -> Self {
        match mokey_core::axes::Up::detect(positions, nodes, frames) {
            mokey_core::axes::Up::Y => Self::Y,
            mokey_core::axes::Up::Z => Self::Z,
        }
    }
}

/// An orbit camera around a target point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Around the up axis, radians.
    pub yaw: f32,
    /// Above the horizon, radians.
    pub pitch: f32,
    pub distance: f32,
    pub target: Vec3,
}

impl Default for Camera {
    fn default() -> Self {
        Self {
            yaw: 0.6,
            pitch: 0.25,
            distance: 4.0,
            target: Vec3::ZERO,
        }
    }
}

impl Camera {
    /// The eye position for this up axis.
    #[must_use]
    pub fn eye(&self, up: UpAxis) -> Vec3 {
        let (s, t) = up.horizontal();
        let u = up.vector();
        let dir =
            (s * self.yaw.cos() + t * self.yaw.sin()) * self.pitch.cos() + u * self.pitch.sin();
        self.target + dir * self.distance
    }

    #[must_use]
    pub fn view_proj(&self, up: UpAxis, aspect: f32) -> Mat4 {
        let eye = self.eye(up);
        let view = glam::camera::rh::view::look_at_mat4(eye, self.target, up.vector());
        let near = (self.distance * 0.01).max(1e-4);
        let far = self.distance * 100.0 + 10.0;
        // wgpu's clip space: z in [0, 1], y up (glam's "directx" convention).
        glam::camera::rh::proj::directx::perspective(0.8, aspect.max(0.01), near, far) * view
    }

    /// Drag to orbit.
    pub fn orbit(&mut self, dx: f32, dy: f32) {
        self.yaw -= dx * 0.008;
        self.pitch = (self.pitch + dy * 0.008).clamp(-1.5, 1.5);
    }

    /// Drag to pan, in screen pixels over a view of `height` pixels.
    pub fn pan(&mut self, up: UpAxis, dx: f32, dy: f32, height: f32) {
        let eye = self.eye(up);
        let forward = (self.target - eye).normalize_or_zero();
        let right = forward.cross(up.vector()).normalize_or_zero();
        let cam_up = right.cross(forward);
        let scale = self.distance * 0.8 / height.max(1.0);
        self.target += (-right * dx + cam_up * dy) * scale;
    }

    /// Scroll or pinch to zoom; `factor` > 1 moves in.
    pub fn zoom(&mut self, factor: f32) {
        if factor.is_finite() && factor > 0.0 {
            self.distance = (self.distance / factor).clamp(1e-3, 1e7);
        }
    }

    /// Frames a box: the target at its centre, far enough to see it whole.
    pub fn frame(&mut self, lo: Vec3, hi: Vec3) {
        if !(lo.is_finite() && hi.is_finite()) {
            return;
        }
        self.target = (lo + hi) * 0.5;
        self.distance = ((hi - lo).length() * 1.25).max(1e-3);
    }
}

/// Colours: the original in slate blue, the recovered from green (no
/// error) through yellow to red (at `red_mm` or more).
pub const ORIGINAL: [f32; 4] = [0.36, 0.55, 0.86, 1.0];

#[must_use]
pub fn error_colour(error_mm: f64, red_mm: f64) -> [f32; 4] {
    let t = if red_mm > 0.0 {
        (error_mm / red_mm).clamp(0.0, 1.0)
    } else {
        0.0
    } as f32;
    if t < 0.5 {
        let u = t * 2.0;
        [0.25 + 0.7 * u, 0.8, 0.3 - 0.1 * u, 1.0]
    } else {
        let u = (t - 0.5) * 2.0;
        [0.95, 0.8 - 0.55 * u, 0.2, 1.0]
    }
}

/// What one skeleton of the scene is drawn from.
#[derive(Debug)]
pub struct Figure<'a> {
    /// Positions of this frame (NaN = missing), file units.
    pub positions: &'a [DVec3],
    pub parents: &'a [Option<usize>],
    /// Shift of the whole figure (for side by side), file units.
    pub offset: DVec3,
    /// Per node colour.
    pub colours: Vec<[f32; 4]>,
}

/// Adds a figure's spheres and bones to the scene.
pub fn add_figure(scene: &mut Scene, figure: &Figure<'_>, radius: f32) {
    let at = |i: usize| -> Option<Vec3> {
        let p = figure.positions[i];
        p.is_finite().then(|| (p + figure.offset).as_vec3())
    };
    for (i, colour) in figure.colours.iter().enumerate() {
        if let Some(p) = at(i) {
            scene.spheres.push([
                p.x, p.y, p.z, radius, colour[0], colour[1], colour[2], colour[3],
            ]);
        }
    }
    for (i, parent) in figure.parents.iter().enumerate() {
        let Some(p) = *parent else { continue };
        if let (Some(a), Some(b)) = (at(p), at(i)) {
            let c = figure.colours[i];
            let r = radius * 0.45;
            scene.bones.push([
                a.x,
                a.y,
                a.z,
                r,
                b.x,
                b.y,
                b.z,
                0.0,
                c[0] * 0.85,
                c[1] * 0.85,
                c[2] * 0.85,
                c[3],
            ]);
        }
    }
}

/// The uniforms for a camera over a ground at `ground` (along up) around
/// `centre`, grid lines every `spacing` over `extent`.
#[must_use]
pub fn uniforms(
    camera: &Camera,
    up: UpAxis,
    aspect: f32,
    ground: f32,
    centre: Vec3,
    spacing: f32,
    extent: f32,
) -> Uniforms {
    let vp = camera.view_proj(up, aspect);
    let eye = camera.eye(up);
    let u = up.vector();
    Uniforms {
        view_proj: vp.to_cols_array_2d(),
        eye: [eye.x, eye.y, eye.z, 0.0],
        up: [u.x, u.y, u.z, 0.0],
        grid: [extent, spacing, ground, 0.0],
        grid_centre: [centre.x, centre.y, centre.z, 0.0],
    }
}

/// Where a world point lands on a view `rect` (None behind the camera).
#[must_use]
pub fn project(view_proj: Mat4, p: Vec3, rect: eframe::egui::Rect) -> Option<eframe::egui::Pos2> {
    let c = view_proj * p.extend(1.0);
    if c.w <= 1e-6 {
        return None;
    }
    let ndc = c.truncate() / c.w;
    Some(eframe::egui::pos2(
        rect.left() + (ndc.x * 0.5 + 0.5) * rect.width(),
        rect.top() + (0.5 - ndc.y * 0.5) * rect.height(),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_standing_figure_points_its_axis_up() {
        // Two markers 1.7 apart along Z, walking 5 units along X.
        let mut positions = Vec::new();
        for f in 0..50 {
            let x = f as f64 * 0.1;
            positions.push(DVec3::new(x, 0.0, 0.0));
            positions.push(DVec3::new(x, 0.1, 1.7));
        }
        assert_eq!(UpAxis::detect(&positions, 2, 50), UpAxis::Z);
        let swapped: Vec<DVec3> = positions
            .iter()
            .map(|p| DVec3::new(p.x, p.z, p.y))
            .collect();
        assert_eq!(UpAxis::detect(&swapped, 2, 50), UpAxis::Y);
    }

    #[test]
    fn the_camera_looks_at_its_target() {
        let c = Camera {
            target: Vec3::new(1.0, 2.0, 3.0),
            ..Camera::default()
        };
        for up in [UpAxis::Y, UpAxis::Z] {
            let vp = c.view_proj(up, 1.5);
            let p = vp * c.target.extend(1.0);
            assert!((p.x / p.w).abs() < 1e-5 && (p.y / p.w).abs() < 1e-5);
            assert!((c.eye(up) - c.target).length() - c.distance < 1e-4);
        }
    }
}
