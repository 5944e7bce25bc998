//! The command line: clap's types for each command and the knobs they share.

use std::path::PathBuf;

use anyhow::Result;
use clap::{Args, Parser, Subcommand};
use mokey_core::LoadOptions;
use mokey_core::extract::{self, Algorithm};
use mokey_core::pipeline;
use mokey_core::recover::Recovery;

use crate::input::InputError;
use crate::limits::LimitArgs;

#[derive(Parser, Debug)]
#[command(
    name = "mokey",
    version,
    about = "Key frames from motion capture, and back."
)]
pub(crate) struct Cli {
    #[command(subcommand)]
    pub(crate) command: Command,
}

#[derive(Subcommand, Debug)]
pub(crate) enum Command {
    /// What a file holds: frames, markers, rate, units, gaps, the skeleton tree, warnings.
    Info {
        file: PathBuf,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        read: ReadArgs,
    },
    /// Extract key frames, recover the motion from them and measure it.
    Extract {
        file: PathBuf,
        #[command(flatten)]
        knobs: Knobs,
        /// Write the key-frame file here.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Write the recovered motion as TRC here.
        #[arg(long)]
        recovered_trc: Option<PathBuf>,
        /// Write the key frames alone (and reference frames) as TRC here.
        #[arg(long)]
        keyframes_trc: Option<PathBuf>,
        /// Each marker its own key frames: the keys per marker that --rate
        /// or --count ask for, on average, split across the markers where
        /// they save the most error (markers mode, linear or cubic; or, on
        /// a skeleton, each joint's rotation and the root's path, slerp or
        /// cubic); -o then writes the per-channel key file (`MOKEYKC1`,
        /// or `MOKEYKJ1` for a skeleton), which `recover` reads.
        #[arg(long)]
        per_channel: bool,
        /// With --per-channel: channels that move together share their key
        /// times where that recovers better at the same file size (a key's
        /// time stored once for them all buys more keys).
        #[arg(long, requires = "per_channel")]
        share_keys: bool,
        /// Write every sample in the TRC outputs, the source's gaps filled
        /// as the representation fills them (by default a sample is written
        /// only where the source had one).
        #[arg(long)]
        fill_gaps: bool,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        mode: ModeArgs,
        #[command(flatten)]
        read: ReadArgs,
        #[command(flatten)]
        limits: LimitArgs,
    },
    /// Key frames out as glTF 2.0 (`.glb` or `.gltf`), for Blender, three.js
    /// and game engines: one node per marker (or joint), one animation that
    /// holds only the key frames. Takes extract's flags: linear recovery as
    /// LINEAR channels, cubic as CUBICSPLINE, slerp on a skeleton as the
    /// joint tree's rotations (LINEAR).
    Export {
        file: PathBuf,
        /// The asset: `.glb` (binary) or `.gltf` (JSON with the buffer inside).
        out: PathBuf,
        #[command(flatten)]
        knobs: Knobs,
        /// Each marker its own key frames: the keys per marker that
        /// --rate or --count ask for, on average, split across the markers
        /// where they save the most error (markers mode, linear or cubic;
        /// on a skeleton each joint's rotation and the root's path, slerp
        /// or cubic).
        #[arg(long)]
        per_channel: bool,
        /// With --per-channel: channels that move together share their key
        /// times (one input accessor) where that recovers better at the
        /// same file size.
        #[arg(long, requires = "per_channel")]
        share_keys: bool,
        #[command(flatten)]
        storage: GltfArgs,
        /// Print one JSON object instead of text (extract's, with the
        /// error of the animation as written, and a `gltf` object).
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        mode: ModeArgs,
        #[command(flatten)]
        read: ReadArgs,
        #[command(flatten)]
        limits: LimitArgs,
    },
    /// Recover the full motion from a key-frame file alone, as TRC.
    Recover {
        keys: PathBuf,
        #[arg(short, long)]
        output: PathBuf,
        /// Write every sample, the source's gaps filled (by default a sample
        /// is written only where the source had one).
        #[arg(long)]
        fill_gaps: bool,
        #[command(flatten)]
        limits: LimitArgs,
    },
    /// Extract over a whole library: every capture under the folders given
    /// (.trc, .c3d, .bvh, .htr, recursively) and the files given, on every
    /// core, one CSV row per file. A file that fails gives its error in its
    /// row; the run goes on.
    Batch {
        /// Folders or files.
        #[arg(required = true)]
        paths: Vec<PathBuf>,
        #[command(flatten)]
        knobs: Knobs,
        /// The table: a row per file (frames, nodes, key frames, errors,
        /// payload, time, warnings, or the error that stopped it).
        #[arg(long)]
        csv: PathBuf,
        /// Write each file's key-frame file here, as its path under the
        /// folder it was found in, with `.keys` added.
        #[arg(long)]
        out_dir: Option<PathBuf>,
        /// Files worked on at once (default: one per core).
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..=256))]
        jobs: Option<u64>,
        /// Print a JSON summary instead of the line.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        mode: ModeArgs,
        #[command(flatten)]
        read: ReadArgs,
        #[command(flatten)]
        limits: LimitArgs,
    },
    /// Index a library by its takes' key poses (thesis §7.1.4): every
    /// capture under the folders given and the files given, each as the
    /// key poses of Cluster 1 (centres held at their key frames) with its
    /// bones, in one JSON file for `mokey similar`.
    Index {
        /// Folders or files.
        #[arg(required = true)]
        paths: Vec<PathBuf>,
        /// The index file to write.
        #[arg(short, long)]
        output: PathBuf,
        /// Print a JSON summary instead of the line.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        mode: ModeArgs,
        #[command(flatten)]
        read: ReadArgs,
    },
    /// Rank an index's takes by how like FILE they are: the symmetric mean
    /// of nearest key-pose distances, on the bones they share by name.
    Similar {
        file: PathBuf,
        /// An index written by `mokey index`.
        #[arg(long)]
        index: PathBuf,
        /// How many takes to list.
        #[arg(long, default_value_t = 10)]
        top: usize,
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        mode: ModeArgs,
        #[command(flatten)]
        read: ReadArgs,
    },
    /// Rate against error for several algorithms: a CSV table and an SVG plot.
    Sweep {
        file: PathBuf,
        /// Comma-separated algorithm names.
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "cluster3,cluster4,uniform,simplify,optimal"
        )]
        algorithms: Vec<String>,
        /// Comma-separated key-frame rates (0–1).
        #[arg(long, value_delimiter = ',', default_value = "0.02,0.05,0.1,0.2")]
        rates: Vec<f64>,
        #[arg(long, default_value = "cubic")]
        recovery: String,
        #[arg(long)]
        csv: Option<PathBuf>,
        #[arg(long)]
        svg: Option<PathBuf>,
        /// Print one JSON object instead of the table.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        mode: ModeArgs,
        #[command(flatten)]
        read: ReadArgs,
    },
    /// The thesis' experiments on the four fixture motions, as a Markdown
    /// page with SVG figures and a CSV (docs/experiments/).
    Report {
        /// Where the page goes.
        #[arg(long, default_value = "docs/experiments")]
        out: PathBuf,
        /// The folder of fixtures.
        #[arg(long, default_value = "tests/fixtures")]
        fixtures: PathBuf,
        /// A reduced grid (2, 5, 10 % and fewer weights), as CI runs it.
        #[arg(long)]
        quick: bool,
    },
    /// Read any input format and write it as TRC (OpenSim reads it); BVH and
    /// HTR also convert to each other (`OUT.bvh`, `OUT.htr`).
    Convert {
        input: PathBuf,
        output: PathBuf,
        /// Digits after the decimal point (default: the shortest exact text).
        #[arg(long)]
        decimals: Option<usize>,
        #[command(flatten)]
        read: ReadArgs,
    },
}

/// How `export` stores the key values.
#[derive(Args, Debug, Clone, Copy)]
pub(crate) struct GltfArgs {
    /// Compact: the animation's data through `EXT_meshopt_compression`
    /// (meshoptimizer's codec, lossless), translations first rounded to
    /// --grid-mm (gltfpack -c's scheme). The file then requires a reader
    /// with the extension: three.js with its MeshoptDecoder, Babylon,
    /// Godot 4, gltfpack.
    #[arg(long)]
    pub(crate) compress: bool,
    /// Round translation keys (and cubic tangents, per second) to a grid of
    /// this many mm, the coarsest power of two of metres within it, so a
    /// key moves by at most half of it (the error reported includes it);
    /// 0 keeps the computed values (with --compress, rotations too stay
    /// f32 rather than normalised 16-bit integers: the codec alone, lossless).
    /// Default: 0.01 with --compress, else 0.
    #[arg(long, value_name = "MM", allow_negative_numbers = true)]
    pub(crate) grid_mm: Option<f64>,
}

/// The knobs of `extract` (SPEC §11).
#[derive(Args, Debug, Clone)]
pub(crate) struct Knobs {
    /// near-optimal (the default) | optimal | cluster1 | cluster2 | cluster3 | cluster4 | window | uniform | simplify | cmeans.
    #[arg(long)]
    pub(crate) algorithm: Option<String>,
    /// Move the chosen key frames while the recovery error falls.
    #[arg(long)]
    pub(crate) refine: bool,
    /// Cluster 1 reaching for the target rate or count in one pass by the
    /// thesis' threshold adjustment 1 or 2 (§7.1.2) instead of the θ
    /// search.
    #[arg(long)]
    pub(crate) adaptive: Option<String>,
    /// The seed of --adaptive's random draws.
    #[arg(long, default_value_t = 1, requires = "adaptive")]
    pub(crate) seed: u64,
    /// Key frames at every foot contact's first and last frame (feet and
    /// contacts found in the source), so a planted foot stays planted.
    #[arg(long)]
    pub(crate) contact_keys: bool,
    /// θ in degrees (clusterings).
    #[arg(long, allow_negative_numbers = true, conflicts_with_all = ["rate", "count"])]
    pub(crate) threshold: Option<f64>,
    /// Target key frames / frames.
    #[arg(long, allow_negative_numbers = true, conflicts_with = "count")]
    pub(crate) rate: Option<f64>,
    /// Target number of key frames.
    #[arg(long)]
    pub(crate) count: Option<usize>,
    /// The fewest key frames such that every frame recovers within this
    /// many mm (the optimum and the default: the exact minimum; the window:
    /// one pass).
    #[arg(long, allow_negative_numbers = true, conflicts_with_all = ["threshold", "rate", "count"])]
    pub(crate) max_error: Option<f64>,
    /// A frame's error for --max-error: worst (its worst marker, the
    /// default) | mean (over its markers).
    #[arg(long, requires = "max_error")]
    pub(crate) norm: Option<String>,
    /// Per-marker weights for --max-error: `NAME=W,…`, `ends` (hands and
    /// feet at 4: held to a quarter of the tolerance), `ends=W`, or
    /// `@FILE` with such items on lines. A weight w holds its marker to
    /// the tolerance / w; 0 leaves it out.
    #[arg(long, requires = "max_error")]
    pub(crate) weights: Option<String>,
    /// A: weight of the root's curvature (Cluster 4).
    #[arg(long, allow_negative_numbers = true)]
    pub(crate) curvature_weight: Option<f64>,
    /// B: weight of the root's |torsion| (Cluster 4).
    #[arg(long, allow_negative_numbers = true)]
    pub(crate) torsion_weight: Option<f64>,
    /// Low-pass cutoff (Hz) of the root path before differencing; 0 = none.
    #[arg(long, allow_negative_numbers = true)]
    pub(crate) smoothing: Option<f64>,
    /// Fixed learning rate η for the centres (default: the mean).
    #[arg(long, allow_negative_numbers = true)]
    pub(crate) eta: Option<f64>,
    /// Weights per tree level, comma-separated (depth 1, 2, …).
    #[arg(long, allow_negative_numbers = true, value_delimiter = ',')]
    pub(crate) level_weights: Vec<f64>,
    /// cubic (the default: Hermite, tangents fitted to the frames between
    /// key frames and stored) | linear (the thesis') | slerp.
    #[arg(long, default_value = "cubic")]
    pub(crate) recovery: String,
}

impl Knobs {
    pub(crate) fn request(&self) -> Result<pipeline::Request> {
        let algorithm = match &self.algorithm {
            None => pipeline::DEFAULT_ALGORITHM,
            Some(a) => Algorithm::from_name(a).ok_or_else(|| {
                let names: Vec<&str> = Algorithm::ALL.iter().map(|a| a.as_str()).collect();
                InputError(format!(
                    "--algorithm: expected one of {}, found {a:?}",
                    names.join(", ")
                ))
            })?,
        };
        let recovery = parse_recovery(&self.recovery)?;
        let norm = match &self.norm {
            None => mokey_core::measure::Norm::default(),
            Some(n) => mokey_core::measure::Norm::from_name(n).ok_or_else(|| {
                InputError(format!("--norm: expected worst or mean, found {n:?}"))
            })?,
        };
        let target = match (self.threshold, self.rate, self.count) {
            _ if self.max_error.is_some() => pipeline::Target::MaxError {
                mm: self.max_error.unwrap_or_default(),
                norm,
            },
            (Some(t), _, _) => pipeline::Target::Threshold(t),
            (_, Some(r), _) => pipeline::Target::Rate(r),
            (_, _, Some(k)) => pipeline::Target::Count(k),
            _ => pipeline::DEFAULT_TARGET,
        };
        let mut params = extract::Params::default();
        if let Some(a) = self.curvature_weight {
            params.curvature_weight = a;
        }
        if let Some(b) = self.torsion_weight {
            params.torsion_weight = b;
        }
        if let Some(s) = self.smoothing {
            // 0 turns the low-pass off; anything else is checked as a cut-off.
            params.smoothing_hz = (s != 0.0).then_some(s);
        }
        if let Some(eta) = self.eta {
            params.centre = extract::CentreUpdate::LearningRate(eta);
        }
        params.level_weights.clone_from(&self.level_weights);
        if let Some(a) = &self.adaptive {
            let scheme = extract::AdaptScheme::from_name(a)
                .ok_or_else(|| InputError(format!("--adaptive: expected 1 or 2, found {a:?}")))?;
            params.adapt = Some(extract::Adapt {
                scheme,
                seed: self.seed,
            });
        }
        Ok(pipeline::Request {
            algorithm,
            target,
            params,
            recovery,
            refine: self.refine,
            contact_keys: self.contact_keys,
            weights: self.weights()?,
        })
    }
}

impl Knobs {
    /// `--weights`, read (from its file with `@FILE`).
    fn weights(&self) -> Result<mokey_core::weights::Weights> {
        let Some(spec) = &self.weights else {
            return Ok(mokey_core::weights::Weights::default());
        };
        let (text, place) = match spec.strip_prefix('@') {
            Some(path) => (
                std::fs::read_to_string(path)
                    .map_err(|e| InputError(format!("--weights: {path}: {e}")))?,
                path.to_owned(),
            ),
            None => (spec.clone(), "--weights".to_owned()),
        };
        Ok(mokey_core::weights::Weights::parse(&text)
            .map_err(|e| InputError(format!("{place}: {e}")))?)
    }
}

pub(crate) fn parse_recovery(name: &str) -> Result<Recovery> {
    Recovery::from_name(name).ok_or_else(|| {
        InputError(format!(
            "--recovery: expected linear, cubic or slerp, found {name:?}"
        ))
        .into()
    })
}

/// The representation key frames are chosen on (SPEC §3).
#[derive(Args, Debug, Clone)]
pub(crate) struct ModeArgs {
    /// markers | skeletal (default: skeletal for BVH and HTR, markers otherwise).
    #[arg(long)]
    pub(crate) mode: Option<String>,
}

impl ModeArgs {
    pub(crate) fn mode(&self) -> Result<Option<mokey_core::Mode>> {
        self.mode
            .as_deref()
            .map(|m| {
                mokey_core::Mode::from_name(m).ok_or_else(|| {
                    InputError(format!("--mode: expected markers or skeletal, found {m:?}")).into()
                })
            })
            .transpose()
    }
}

#[derive(Args, Debug, Clone, Copy)]
pub(crate) struct ReadArgs {
    /// Treat samples written as exactly (0, 0, 0) as missing markers.
    #[arg(long)]
    pub(crate) zeros_missing: bool,
    /// Threads that read a long TRC (default: one per core, at most 8).
    /// `info` reads on one thread: it keeps no positions, which is quicker.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=64))]
    pub(crate) threads: Option<u64>,
}

impl ReadArgs {
    pub(crate) fn options(self) -> LoadOptions {
        LoadOptions {
            trc: mokey_core::trc::ReadOptions {
                zeros_are_missing: self.zeros_missing,
            },
        }
    }
}
