//! bridgerecon-synth: procedural long-span bridges and UAV photogrammetry simulation
//! (paper §3.1), written as COLMAP workspaces with ground truth.
//!
//! * [`params`] — [`BridgeParams`] with documented ranges and seeded sampling.
//! * [`bridge`] — the ground-truth parse tree (paper Fig. 4) and the same components
//!   enumerated directly.
//! * [`rig`] — UAV camera rig; [`render`] — z-buffered rasteriser; [`terrain`].
//! * [`generate_sample`] — one sample in memory; [`write_workspace`] writes it;
//!   [`generate_dataset`] writes many (resumable); [`training_sample`] is the
//!   compact training form (sparse cloud + a few views with masks, normalised frame);
//!   [`generate_shards`] writes it as compact shards.
//!
//! Frames (DESIGN.md): world = COLMAP frame (metres); the tree lives in the
//! bridge-local normalised frame `bridge.frame` (OBB centre, x along the bridge,
//! scaled so the OBB height is 1).

pub mod bridge;
mod error;
pub mod params;
pub mod render;
pub mod rig;
mod sample;
mod shard;
pub mod terrain;
mod training;
mod vecmath;
mod write;

pub use bridge::{build_bridge, Bridge, Member, Placement};
pub use error::{Result, SynthError};
pub use params::{BridgeParams, CableArrangement, Family, TowerShape, TrussType, RANGES};
pub use rig::RigOptions;
pub use sample::{
    generate_sample, sample_params, PointSource, Preset, Sample, SparseFormat, SynthOptions,
};
pub use shard::{encode_shard, generate_shards, shard_path, SHARD_MAGIC};
pub use training::{training_sample, TrainingOptions, TrainingSample, TrainingView};
pub use write::{generate_dataset, obb_json, png_grey, sample_dir, sample_seed, write_workspace};
