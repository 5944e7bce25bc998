//! Real captures bundled with the app (their provenance and licences are in
//! `tests/fixtures/README.md` and the README): the app opens with the first
//! one playing. The desktop build embeds them; the web page fetches them
//! from `examples/` beside it (`scripts/web.sh` copies them there), which
//! keeps the wasm small.

/// A bundled example: its menu label and file name (under `tests/fixtures`).
#[derive(Clone, Copy, Debug)]
pub struct Example {
    pub label: &'static str,
    pub path: &'static str,
    pub file_name: &'static str,
}

/// The examples, the default first.
pub const EXAMPLES: [Example; 3] = [
    Example {
        label: "Walk - OpenSim crouch-gait trial (TRC, 22 markers)",
        path: "opensim-core/hist_walk1.trc",
        file_name: "hist_walk1.trc",
    },
    Example {
        label: "Backflip - SNU MASS (BVH, 37 joints)",
        path: "mass-snu/backflip.bvh",
        file_name: "backflip.bvh",
    },
    Example {
        label: "Tennis serve - Kinetics Toolkit (C3D, 39 markers)",
        path: "kineticstoolkit/kinematics_tennis_serve.c3d",
        file_name: "kinematics_tennis_serve.c3d",
    },
];

impl Example {
    /// The embedded bytes (desktop builds).
    #[cfg(not(target_arch = "wasm32"))]
    #[must_use]
    pub fn bytes(&self) -> &'static [u8] {
        match self.file_name {
            "hist_walk1.trc" => include_bytes!("../../tests/fixtures/opensim-core/hist_walk1.trc"),
            "backflip.bvh" => include_bytes!("../../tests/fixtures/mass-snu/backflip.bvh"),
            _ => include_bytes!("../../tests/fixtures/kineticstoolkit/kinematics_tennis_serve.c3d"),
        }
    }
}
