//! Bridge parameters: what a procedural bridge is made of, drawn from documented,
//! realistic ranges (metres).
//!
//! Every continuous field of [`BridgeParams`] has a documented range in [`RANGES`];
//! [`BridgeParams::validate`] checks each of them and the discrete constraints
//! (tower count 1–3, cable planes 1–3, 6–30 cables per side, ...).
//! [`BridgeParams::sample`] draws a bridge uniformly inside the ranges from a seeded
//! ChaCha8 generator, so the same seed gives the same bridge.
//!
//! The ranges follow common practice for steel-truss cable-stayed bridges
//! (e.g. Gimsing & Georgakis, *Cable Supported Bridges*, 3rd ed.): tower height above
//! the deck ≈ 0.18–0.26 of the main span, side span ≈ 0.3–0.5 of the main span,
//! truss depth 6–14 m, panels 8–16 m, decks 15–40 m wide.

use crate::{Result, SynthError};
use rand::Rng;
use serde::{Deserialize, Serialize};

/// The bridge family: the structural system and the deck type.
///
/// Suspension bridges have two H towers, two parabolic main cables (straight
/// segments between hanger points) with straight back-stays to anchorages, and
/// vertical hangers at every deck panel node of the main span. Their main-cable
/// segments and hangers are explicit leaves (a parabola is not a translate-2D copy);
/// the deck, the planes and the halves are still similar nodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Family {
    /// Cable-stayed bridge, steel truss deck.
    CableStayedTruss,
    /// Cable-stayed bridge, box-girder deck (segments of `panel_length`, the truss
    /// fields unused).
    CableStayedBox,
    /// Suspension bridge, steel truss deck.
    SuspensionTruss,
    /// Suspension bridge, box-girder deck.
    SuspensionBox,
}

impl Family {
    /// True for the two suspension families.
    pub fn is_suspension(self) -> bool {
        matches!(self, Family::SuspensionTruss | Family::SuspensionBox)
    }
    /// True for the two truss-deck families.
    pub fn is_truss(self) -> bool {
        matches!(self, Family::CableStayedTruss | Family::SuspensionTruss)
    }
}

/// Smallest main span of a suspension bridge, m.
pub const SUSPENSION_MIN_SPAN: f64 = 300.0;

/// The shape of a tower (pylon). Towers are irregular shapes in the parse tree.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TowerShape {
    /// Two vertical legs outside the deck, joined by one portal beam under the deck
    /// and `cross_beams` (1–3) beams above it. Cables anchor in the legs.
    H { cross_beams: u8 },
    /// Two inclined legs meeting at an apex, with a vertical head that holds the
    /// cable anchors.
    A,
    /// A vertical head above the deck that splits into two inclined legs.
    InvertedY,
    /// Inverted-Y above the deck whose legs turn back inwards below it.
    Diamond,
    /// One vertical column on the bridge axis.
    SinglePylon,
}

/// How the cables of one family meet the tower.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CableArrangement {
    /// Every cable anchored at the tower top.
    Fan,
    /// Anchors spread over the upper `anchor_zone` of the tower.
    SemiFan,
    /// Parallel cables, anchors spread over most of the tower height.
    Harp,
}

/// The web pattern of the truss deck.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrussType {
    /// Two diagonals per panel (a V), verticals optional.
    Warren,
    /// One diagonal and one vertical per panel.
    Pratt,
    /// One vertical and two half diagonals meeting at mid-height (a K).
    K,
}

/// One procedural bridge, in metres. The bridge-local metre frame has x along the
/// bridge (origin at mid-length), y across, z up with the ground at `z = 0`.
///
/// Layout: towers at `x = 0` (1 tower), `±main_span/2` (2 towers) or `0, ±main_span`
/// (3 towers); the deck runs over `|x| ≤ deck_length()/2`; bottom chords at
/// `z = clearance`, top chords at `clearance + truss_depth`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BridgeParams {
    pub family: Family,
    /// Number of towers, 1–3.
    pub towers: u8,
    /// Main span, m: [150, 1000] (1 tower: [150, 600], the length of both spans).
    pub main_span: f64,
    /// Side span / main span, [0.3, 0.5] (unused with one tower).
    pub side_span_ratio: f64,
    /// Ground to bottom chord, m: [15, 60].
    pub clearance: f64,
    pub tower_shape: TowerShape,
    /// Tower height above the top chord / main span, [0.18, 0.26] (cable-stayed).
    pub tower_height_ratio: f64,
    /// Tower leg section across the bridge (y), m: [3, 8].
    pub tower_leg_width: f64,
    /// Tower leg section along the bridge (x), m: [4, 10].
    pub tower_leg_depth: f64,
    /// Number of cable planes, 1–3 (H towers: 2).
    pub cable_planes: u8,
    pub arrangement: CableArrangement,
    /// Cables per side of a tower and per plane, 6–30.
    pub cables_per_side: u8,
    /// Cable radius, m: [0.06, 0.18].
    pub cable_radius: f64,
    /// Tower anchor zone (semi-fan: top part holding the anchors) / tower height
    /// above the deck, [0.1, 0.3].
    pub anchor_zone: f64,
    pub truss_type: TrussType,
    /// Verticals in every panel (Pratt and K always have them).
    pub verticals: bool,
    /// Nominal panel length, m: [8, 16]; the built panel is adjusted so the half deck
    /// holds a whole number of panels.
    pub panel_length: f64,
    /// Truss depth (bottom to top chord axis), m: [6, 14].
    pub truss_depth: f64,
    /// Box girder depth, m: [2.5, 4.5] (box-girder decks).
    pub girder_depth: f64,
    /// Main cable sag / main span, [0.09, 0.12] (suspension bridges).
    pub sag_ratio: f64,
    /// Main cable radius, m: [0.25, 0.6] (suspension bridges).
    pub main_cable_radius: f64,
    /// Deck width (between the two truss planes), m: [15, 40].
    pub deck_width: f64,
    /// Chord section (square), m: [0.8, 1.6].
    pub chord_size: f64,
    /// Web (diagonal, vertical) section, m: [0.4, 0.9].
    pub web_size: f64,
    /// Floor beam depth, m: [1.0, 2.2].
    pub floor_beam_depth: f64,
    /// Lateral bracing section, m: [0.25, 0.5].
    pub bracing_size: f64,
    /// Lateral bracing in the top chord plane as well as the bottom one.
    pub top_bracing: bool,
    /// Auxiliary piers per side span (per span with one tower), 0–2.
    pub aux_piers: u8,
    /// Pier column section, m: [2, 5].
    pub pier_size: f64,
    /// Abutment length along the bridge, m: [4, 10].
    pub abutment_length: f64,
}

/// The documented range of one continuous parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    pub name: &'static str,
    pub min: f64,
    pub max: f64,
}

/// The documented ranges of every continuous field of [`BridgeParams`].
pub const RANGES: &[Range] = &[
    Range {
        name: "main_span",
        min: 150.0,
        max: 1000.0,
    },
    Range {
        name: "side_span_ratio",
        min: 0.3,
        max: 0.5,
    },
    Range {
        name: "clearance",
        min: 15.0,
        max: 60.0,
    },
    Range {
        name: "tower_height_ratio",
        min: 0.18,
        max: 0.26,
    },
    Range {
        name: "tower_leg_width",
        min: 3.0,
        max: 8.0,
    },
    Range {
        name: "tower_leg_depth",
        min: 4.0,
        max: 10.0,
    },
    Range {
        name: "cable_radius",
        min: 0.06,
        max: 0.18,
    },
    Range {
        name: "anchor_zone",
        min: 0.1,
        max: 0.3,
    },
    Range {
        name: "panel_length",
        min: 8.0,
        max: 16.0,
    },
    Range {
        name: "truss_depth",
        min: 6.0,
        max: 14.0,
    },
    Range {
        name: "girder_depth",
        min: 2.5,
        max: 4.5,
    },
    Range {
        name: "sag_ratio",
        min: 0.09,
        max: 0.12,
    },
    Range {
        name: "main_cable_radius",
        min: 0.25,
        max: 0.6,
    },
    Range {
        name: "deck_width",
        min: 15.0,
        max: 40.0,
    },
    Range {
        name: "chord_size",
        min: 0.8,
        max: 1.6,
    },
    Range {
        name: "web_size",
        min: 0.4,
        max: 0.9,
    },
    Range {
        name: "floor_beam_depth",
        min: 1.0,
        max: 2.2,
    },
    Range {
        name: "bracing_size",
        min: 0.25,
        max: 0.5,
    },
    Range {
        name: "pier_size",
        min: 2.0,
        max: 5.0,
    },
    Range {
        name: "abutment_length",
        min: 4.0,
        max: 10.0,
    },
];

/// Largest main span with a single tower (both spans together), m.
pub const SINGLE_TOWER_MAX_SPAN: f64 = 600.0;

fn range(name: &str) -> Range {
    RANGES
        .iter()
        .copied()
        .find(|r| r.name == name)
        .unwrap_or(Range {
            name: "?",
            min: f64::NEG_INFINITY,
            max: f64::INFINITY,
        })
}

impl BridgeParams {
    /// The value of a continuous field by its [`RANGES`] name.
    pub fn value(&self, name: &str) -> Option<f64> {
        Some(match name {
            "main_span" => self.main_span,
            "side_span_ratio" => self.side_span_ratio,
            "clearance" => self.clearance,
            "tower_height_ratio" => self.tower_height_ratio,
            "tower_leg_width" => self.tower_leg_width,
            "tower_leg_depth" => self.tower_leg_depth,
            "cable_radius" => self.cable_radius,
            "anchor_zone" => self.anchor_zone,
            "panel_length" => self.panel_length,
            "truss_depth" => self.truss_depth,
            "girder_depth" => self.girder_depth,
            "sag_ratio" => self.sag_ratio,
            "main_cable_radius" => self.main_cable_radius,
            "deck_width" => self.deck_width,
            "chord_size" => self.chord_size,
            "web_size" => self.web_size,
            "floor_beam_depth" => self.floor_beam_depth,
            "bracing_size" => self.bracing_size,
            "pier_size" => self.pier_size,
            "abutment_length" => self.abutment_length,
            _ => return None,
        })
    }

    /// Draws a bridge uniformly inside the documented ranges.
    pub fn sample<R: Rng>(rng: &mut R) -> BridgeParams {
        let u = |rng: &mut R, name: &str| {
            let r = range(name);
            rng.random_range(r.min..=r.max)
        };
        let family = match rng.random_range(0..6u8) {
            0 | 1 => Family::CableStayedTruss,
            2 | 3 => Family::CableStayedBox,
            4 => Family::SuspensionTruss,
            _ => Family::SuspensionBox,
        };
        let mut towers = rng.random_range(1..=3u8);
        let mut tower_shape = match rng.random_range(0..5u8) {
            0 => TowerShape::H {
                cross_beams: rng.random_range(1..=3u8),
            },
            1 => TowerShape::A,
            2 => TowerShape::InvertedY,
            3 => TowerShape::Diamond,
            _ => TowerShape::SinglePylon,
        };
        if family.is_suspension() {
            towers = 2;
            tower_shape = TowerShape::H {
                cross_beams: rng.random_range(1..=3u8),
            };
        }
        let cable_planes = match tower_shape {
            TowerShape::H { .. } => 2,
            _ => rng.random_range(1..=3u8),
        };
        let arrangement = match rng.random_range(0..3u8) {
            0 => CableArrangement::Fan,
            1 => CableArrangement::SemiFan,
            _ => CableArrangement::Harp,
        };
        let truss_type = match rng.random_range(0..3u8) {
            0 => TrussType::Warren,
            1 => TrussType::Pratt,
            _ => TrussType::K,
        };
        let verticals = truss_type != TrussType::Warren || rng.random_bool(0.5);
        let mut main_span = u(rng, "main_span");
        if towers == 1 {
            main_span = main_span.min(SINGLE_TOWER_MAX_SPAN);
        }
        if family.is_suspension() {
            main_span = main_span.max(SUSPENSION_MIN_SPAN);
        }
        BridgeParams {
            family,
            towers,
            main_span,
            side_span_ratio: u(rng, "side_span_ratio"),
            clearance: u(rng, "clearance"),
            tower_shape,
            tower_height_ratio: u(rng, "tower_height_ratio"),
            tower_leg_width: u(rng, "tower_leg_width"),
            tower_leg_depth: u(rng, "tower_leg_depth"),
            cable_planes,
            arrangement,
            cables_per_side: rng.random_range(6..=30u8),
            cable_radius: u(rng, "cable_radius"),
            anchor_zone: u(rng, "anchor_zone"),
            truss_type,
            verticals,
            panel_length: u(rng, "panel_length"),
            truss_depth: u(rng, "truss_depth"),
            girder_depth: u(rng, "girder_depth"),
            sag_ratio: u(rng, "sag_ratio"),
            main_cable_radius: u(rng, "main_cable_radius"),
            deck_width: u(rng, "deck_width"),
            chord_size: u(rng, "chord_size"),
            web_size: u(rng, "web_size"),
            floor_beam_depth: u(rng, "floor_beam_depth"),
            bracing_size: u(rng, "bracing_size"),
            top_bracing: rng.random_bool(0.5),
            aux_piers: rng.random_range(0..=2u8),
            pier_size: u(rng, "pier_size"),
            abutment_length: u(rng, "abutment_length"),
        }
    }

    /// Checks every documented range and discrete constraint; the error names the
    /// field (`params.<name>`).
    pub fn validate(&self) -> Result<()> {
        for r in RANGES {
            let v = self.value(r.name).unwrap_or(f64::NAN);
            let max = if r.name == "main_span" && self.towers == 1 {
                SINGLE_TOWER_MAX_SPAN
            } else {
                r.max
            };
            let min = if r.name == "main_span" && self.family.is_suspension() {
                SUSPENSION_MIN_SPAN
            } else {
                r.min
            };
            if !(v >= min && v <= max) {
                return Err(SynthError::OutOfRange {
                    name: format!("params.{}", r.name),
                    value: v,
                    min,
                    max,
                });
            }
        }
        let int = |name: &str, v: u8, min: u8, max: u8| {
            if v < min || v > max {
                Err(SynthError::OutOfRange {
                    name: format!("params.{name}"),
                    value: v as f64,
                    min: min as f64,
                    max: max as f64,
                })
            } else {
                Ok(())
            }
        };
        int("towers", self.towers, 1, 3)?;
        int("cable_planes", self.cable_planes, 1, 3)?;
        int("cables_per_side", self.cables_per_side, 6, 30)?;
        int("aux_piers", self.aux_piers, 0, 2)?;
        if let TowerShape::H { cross_beams } = self.tower_shape {
            int("tower_shape.cross_beams", cross_beams, 1, 3)?;
            int("cable_planes", self.cable_planes, 2, 2)?;
        }
        if self.family.is_suspension() {
            int("towers", self.towers, 2, 2)?;
            if !matches!(self.tower_shape, TowerShape::H { .. }) {
                return Err(SynthError::Invalid(format!(
                    "params.tower_shape = {:?}, but a suspension bridge has H towers",
                    self.tower_shape
                )));
            }
        }
        if self.truss_type != TrussType::Warren && !self.verticals {
            return Err(SynthError::Invalid(format!(
                "params.verticals = false, but a {:?} truss always has verticals",
                self.truss_type
            )));
        }
        Ok(())
    }

    /// Side span, m (0 with one tower).
    pub fn side_span(&self) -> f64 {
        if self.towers == 1 {
            0.0
        } else {
            self.side_span_ratio * self.main_span
        }
    }

    /// Deck length between the abutments, m.
    pub fn deck_length(&self) -> f64 {
        match self.towers {
            1 => self.main_span,
            2 => self.main_span + 2.0 * self.side_span(),
            _ => 2.0 * self.main_span + 2.0 * self.side_span(),
        }
    }

    /// Deck panels (truss panels or girder segments) in each half of the deck: the
    /// half deck over the nominal [`BridgeParams::panel_length`], rounded, at least 1
    /// (the built panel is the half deck over this count).
    pub fn panels_per_half(&self) -> u32 {
        (0.5 * self.deck_length() / self.panel_length)
            .round()
            .max(1.0) as u32
    }

    /// Tower x positions (metre frame), ascending.
    pub fn tower_x(&self) -> Vec<f64> {
        match self.towers {
            1 => vec![0.0],
            2 => vec![-0.5 * self.main_span, 0.5 * self.main_span],
            _ => vec![-self.main_span, 0.0, self.main_span],
        }
    }

    /// Deck depth (truss depth or girder depth), m.
    pub fn deck_depth(&self) -> f64 {
        if self.family.is_truss() {
            self.truss_depth
        } else {
            self.girder_depth
        }
    }

    /// Tower height above the top chord, m: `tower_height_ratio · main_span` for
    /// cable-stayed bridges, `(sag_ratio + 0.02) · main_span` for suspension bridges
    /// (the main cable's lowest point then clears the deck by 2 % of the span, less
    /// the saddle).
    pub fn tower_height(&self) -> f64 {
        if self.family.is_suspension() {
            (self.sag_ratio + 0.02) * self.main_span
        } else {
            self.tower_height_ratio * self.main_span
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn every_range_has_a_field() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let p = BridgeParams::sample(&mut rng);
        for r in RANGES {
            assert!(p.value(r.name).is_some(), "{}", r.name);
            assert!(r.min < r.max);
        }
    }

    #[test]
    fn out_of_range_names_the_field() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let mut p = BridgeParams::sample(&mut rng);
        p.truss_depth = 30.0;
        let e = p.validate().expect_err("must fail").to_string();
        assert!(e.contains("params.truss_depth"), "{e}");
    }

    proptest::proptest! {
        #[test]
        fn sampled_params_are_inside_their_ranges(seed in 0u64..u64::MAX) {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let p = BridgeParams::sample(&mut rng);
            proptest::prop_assert!(p.validate().is_ok(), "{:?}", p.validate());
        }
    }
}
