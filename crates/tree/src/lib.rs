//! bridgerecon-tree: the structural parse tree (paper §2.3.3, Algorithm 1, Fig. 4).
//!
//! * [`Node`] — `Split(left, right)`, `Similar(child, SimilarParams)`, `Shape(Leaf)`.
//! * [`SimilarParams`] — translate-1D / translate-2D / reflect, with the paper's
//!   16-float form ([`SimilarParams::to_vec16`], [`SimilarParams::from_vec16`]).
//! * [`Shape`] — geom's [`Cuboid`](bridgerecon_geom::Cuboid) (8 floats) and
//!   [`Cylinder`](bridgerecon_geom::Cylinder) (7 floats), or an [`Irregular`]
//!   occupancy grid.
//! * [`LocalFrame`] — the bridge-local normalised frame, from the 7-DoF OBB.
//! * [`Component`] — the output of assembly: one copy of one shape, in local and
//!   world frames.
//!
//! # Tree paths
//! A node is named by the steps from the root: the root is `"/"`, a split's children
//! append `/0` (left) and `/1` (right), a similar node's child appends `/s`.
//! Example: `"/0/s/1"` is the right child of the child of the similar node that is
//! the root's left child.

mod assemble;
mod clamp;
mod compare;
mod component;
pub mod decode;
mod dedup;
mod error;
mod fill;
mod fit;
mod frame;
mod json;
mod mesh;
mod node;
mod period;
mod row;
mod search;
mod stats;
mod validate;
mod visibility;

pub use assemble::{
    assemble, assemble_doc, component_count, map_shape, merge_distances, move_endpoints,
    reflection, shape_to_local, shape_to_world, similar_copy, AssembleOptions,
    DEFAULT_MAX_COMPONENTS, DEFAULT_MERGE_TOLERANCE,
};
pub use compare::{
    compare, node_label, nodes_by_path, shape_error, tree_edit_distance, Comparison, ShapeError,
};
pub use json::{TreeDoc, FORMAT, VERSION};
pub use mesh::{mesh_irregulars, MeshOptions, OCCUPANCY_ISO};
pub use stats::{shape_data_size, TreeStats};

pub use clamp::{
    clamp_to_box, frame_bounds, set_leaf_x, set_mirror_planes, set_tall_heights, snap_directions,
    snap_directions_with, tall_leaves, Clamp, MirrorPlane, TallLeaf, TowerLeaf,
};
pub use component::Component;
pub use dedup::{drop_duplicate_leaves, DUPLICATE_MIN_RUN};
pub use error::{Result, TreeError};
pub use fill::{fill_unexplained, FillOptions, FillPart, FillReport};
pub use fit::{
    fit_subtree, fit_to_points, fit_to_points_keeping, row_fills, FitOptions, FitReport,
    KEEP_ALONG, KEEP_HEIGHT,
};
pub use frame::{reframe, LocalFrame};
pub use node::{
    Affine, ComponentKind, Irregular, Leaf, Node, NodeType, Shape, SimilarParams, SimilarType,
    MAX_COPIES, MIN_DIR_NORM,
};
pub use row::{
    cable_fans, deck_fans, deck_half_width, deck_row, insert_before, pier_row_node, pier_rows,
    remove_from_split, set_cable_fan, set_fan_anchors, set_fan_plane, set_fan_step, set_pier_row,
    set_row, set_row_segment, single_cuboids, CableFan, DeckFan, FanChange, PierRowAt, PierRowSpec,
    RowChange, SegmentChange,
};
pub use search::{plain_distance, search_structure, SearchOptions, SearchReport, SearchTry};
pub use visibility::{Visibility, VisibilityOptions};

/// Tree-path syntax (see the crate docs): the root is `"/"`, children of a split are
/// `/0` and `/1`, the child of a similar node is `/s`.
pub mod path {
    /// The root's path.
    pub const ROOT: &str = "/";
    /// The path of a child: `parent` + `/` + `step` (`"0"`, `"1"` or `"s"`).
    pub fn child(parent: &str, step: &str) -> String {
        if parent == ROOT {
            format!("/{step}")
        } else {
            format!("{parent}/{step}")
        }
    }
}
