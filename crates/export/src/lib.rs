//! bridgerecon-export: files that real clients open, from assembled components.
//!
//! All writers take `&[bridgerecon_tree::Component]` and use each component's
//! `world` shape (COLMAP world frame, z up, metres); assemble a tree with the OBB
//! first ([`world_components`]). Every file is written to a temporary path in the
//! target folder and renamed into place.
//!
//! * [`write_glb`] / [`glb_bytes`] — glTF 2.0 binary: one node per component named
//!   `"<family> <tree path>[#copies]"`, `extras` with kind, family, parameters and
//!   tree path; one shared unit mesh per primitive kind placed by node TRS; irregular
//!   components as their own meshes (marching cubes over the occupancy when no mesh
//!   is carried); a material per family; a root node turning z-up into glTF's y-up.
//!   Layout details in the [`glb`] module.
//! * [`write_obj`] (a group per component), [`write_ply`] (a component id per face).
//! * [`write_components_csv`] / [`components_csv`] — one row per component.
//! * [`write_viewer_html`] / [`viewer_html`] — a self-contained three.js page.
//!
//! Bad input gives an [`ExportError`] naming the component id and tree path
//! (zero-length axis, non-positive section), the name (empty, control characters,
//! not UTF-8: [`name_from_bytes`]) or the path (non-UTF-8 viewer path).

mod atomic;
mod error;
pub mod glb;
mod mesh_files;
mod model;
mod table;
mod viewer;

pub use error::{ExportError, Result};
pub use glb::{glb_bytes, write_glb, GlbOptions, NodeExtras};
pub use mesh_files::{write_obj, write_ply};
pub use model::{
    check_component, check_name, component_mesh, family_color, name_from_bytes, node_name, volume,
    OCCUPANCY_ISO,
};
pub use table::{components_csv, write_components_csv, CSV_HEADER};
pub use viewer::{viewer_html, write_viewer_html};

/// Assembles a tree document into world components for export.
///
/// The OBB that places the bridge-local frame in the world is `obb` when given
/// (e.g. read from `labels/obb.json`), else the document's own `"obb"`; with
/// neither, [`ExportError::MissingObb`] names `source` (e.g. the tree.json path),
/// so a tree is never exported silently in normalised units. Tree errors (invalid
/// trees, degenerate copies) keep their tree paths.
pub fn world_components(
    doc: &bridgerecon_tree::TreeDoc,
    obb: Option<bridgerecon_tree::LocalFrame>,
    opts: &bridgerecon_tree::AssembleOptions,
    source: &str,
) -> Result<Vec<bridgerecon_tree::Component>> {
    let frame = obb
        .or(doc.obb)
        .ok_or_else(|| ExportError::MissingObb(source.to_string()))?;
    Ok(bridgerecon_tree::assemble(&doc.root, &frame, opts)?)
}
