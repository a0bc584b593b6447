//! Structure search: the decoder proposes, the cloud decides.
//!
//! The node classifier is often unsure: on held-out bridges most of its mistakes
//! give the true type a probability of 0.2–0.5 (an end post too thin to see in a
//! 64-pixel view, a truss deck told from a box girder by a few points). The fit
//! ([`crate::fit_to_points`]) keeps the decoder's structure, so such a mistake
//! stays in the model. [`search_structure`] tries the runner-up type at the nodes
//! where it is most probable: the tree is decoded again with that node's type
//! forced ([`crate::decode::decode_forced`] — everything outside the node's subtree
//! decodes as before), the new subtree replaces the old one in the fitted tree,
//! only that subtree is fitted ([`crate::fit_subtree`], the same surface spacing,
//! so the costs compare), and the change is kept when both the whole tree's fit cost
//! `J` and the plain distance `D` fall (see [`SearchOptions::plain_truncate`]).
//! Nodes of an accepted subtree become candidates in turn; candidates inside a
//! replaced subtree are dropped. Last, children of splits whose removal lowers `D`
//! are pruned: parts far from every point. Alternatives never raise `J`; the same
//! inputs give the same tree.

use crate::clamp::clamp_to_box;
use crate::decode::{decode_forced, Choice, DecodeOptions, HeadRunner};
use crate::fit::{fit_subtree, under, unexplained, CostModel, FitOptions, FitReport};
use crate::node::Node;
use crate::{component_count, path};
use std::collections::{BTreeMap, BTreeSet};

/// Options of [`search_structure`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchOptions {
    /// A node is a candidate when its runner-up type has at least this probability.
    pub min_prob: f32,
    /// The most alternatives tried (each is a decode and a subtree fit).
    pub max_tries: usize,
    /// Cost evaluations of each alternative's subtree fit.
    pub evaluations: usize,
    /// Then remove the parts that explain no points: a child of a split whose
    /// removal lowers the plain distance `D` (the split becomes its other child).
    pub prune: bool,
    /// The plain two-sided distance `D` is `J` without the price per component, with
    /// the model's distances to the cloud not truncated (a part far from every
    /// point costs all of its distance) and the cloud's truncated at this (local
    /// units, 1 = the box height; stray points cannot pull the model out). `D` must
    /// fall, with `J`, for an alternative to be kept, and alone decides a removal:
    /// at the fit's few metres a far part costs as little as a near miss, and
    /// with the price per component a truss would be traded for a box only
    /// because it has more members.
    pub plain_truncate: f64,
    /// A removal is kept only when the parts removed explain at most this fraction
    /// of the cloud: points within the fit's final truncation of the model before
    /// and farther after. Without it `D`, whose cloud side is truncated, can prefer
    /// dropping half a misplaced bridge to keeping the half that does lie on points
    /// (it did, with networks trained on another generation of the synthetic
    /// bridges: 99 % of the components went on 4 of 20 test bridges). At 1 % it also
    /// blocked removals that helped the shipped model (test bridges 5 and 19); at
    /// 5 % those are kept.
    pub prune_support: f64,
}

impl Default for SearchOptions {
    /// Runner-up probability ≥ 0.2, 16 tries of 400 evaluations, pruning on (parts
    /// explaining ≤ 5 % of the cloud).
    fn default() -> Self {
        SearchOptions {
            min_prob: 0.2,
            max_tries: 16,
            evaluations: 400,
            prune: true,
            plain_truncate: 0.25,
            prune_support: 0.05,
        }
    }
}

/// One alternative tried.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SearchTry {
    /// The node's path.
    pub path: String,
    /// Node types (`split`, `similar`, `shape`): the one the tree had and the one tried.
    pub from: &'static str,
    pub to: &'static str,
    /// The classifier's probability of the type tried.
    pub prob: f32,
    /// The whole tree's fit cost `J` and plain distance `D` with the alternative
    /// (`None` when it failed).
    pub cost: Option<f64>,
    pub plain: Option<f64>,
    pub accepted: bool,
    /// Why the alternative could not be evaluated.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

/// What [`search_structure`] did.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SearchReport {
    /// Fit cost `J` (the fit's final truncation and spacing) before and after. The
    /// alternatives never raise it; pruning, judged at a larger truncation, may.
    pub cost_before: f64,
    pub cost_after: f64,
    /// Candidates found (runner-up probability ≥ the threshold) at the start.
    pub candidates: usize,
    pub tries: Vec<SearchTry>,
    /// The subtrees removed by pruning (paths in the tree before pruning, which
    /// are the decoder's paths), and the components they held.
    pub pruned: Vec<String>,
    pub pruned_components: usize,
    /// The plain distance `D` ([`SearchOptions::plain_truncate`]) before and after.
    pub plain_before: f64,
    pub plain_after: f64,
    /// Cost evaluations of all the subtree fits and removals.
    pub evaluations: usize,
    pub components_before: usize,
    pub components_after: usize,
}

const TYPE_NAMES: [&str; 3] = ["split", "similar", "shape"];

/// Candidates of `choices` (runner-up probability ≥ `min`), most probable first;
/// ties by path, so the order is deterministic.
fn candidates(choices: &[Choice], min: f32) -> Vec<(String, usize, usize, f32)> {
    let mut out: Vec<(String, usize, usize, f32)> = choices
        .iter()
        .filter_map(|c| {
            let (k, p) = c.runner_up();
            (k < 3 && p >= min).then(|| (c.path.clone(), c.chosen, k, p))
        })
        .collect();
    out.sort_by(|a, b| b.3.total_cmp(&a.3).then_with(|| a.0.cmp(&b.0)));
    out
}

/// Tries the runner-up node types of `choices` (the decode of `root_code` that gave
/// `root`, with `forced` types already in it) on the fitted tree `root`; see the
/// module docs. `points` is the cloud in the bridge-local frame, `fit_opts` the fit's
/// options (its `bounds`, when set, also clamp the alternatives' translations, as
/// recon clamps the decoded tree) and `fit` the report of the fit that gave `root`
/// (its spacing and final cost). `kept` names the subtrees whose numbers were read
/// from the cloud (recon's rows: the deck's panels, the fans, the hangers, the piers):
/// no alternative is tried, and nothing pruned, at a node that holds one or lies
/// inside one. Thin members whose fitted places miss the cloud by a
/// little (a fan's stays, a truss's web) explain few points and cost `D` more than
/// their absence; on the 20 table bridges with the true boxes given the pruning had
/// taken 2 fans and 5 truss decks' members (or whole planes of them) out of rows
/// the cloud had counted, 14 of the 20 within 2 % of the truth's components before
/// it and 11 after. Alternatives that fail to decode or fit are
/// recorded with a note and skipped: the search itself does not fail.
#[allow(clippy::too_many_arguments)]
pub fn search_structure(
    heads: &mut dyn HeadRunner,
    root_code: &[f32],
    decode_opts: &DecodeOptions,
    choices: &[Choice],
    forced: &mut BTreeMap<String, usize>,
    root: &mut Node,
    points: &[[f64; 3]],
    fit_opts: &FitOptions,
    fit: &FitReport,
    opts: &SearchOptions,
    kept: &[String],
) -> SearchReport {
    let n0 = component_count(root) as usize;
    let mut report = SearchReport {
        cost_before: fit.cost_after,
        cost_after: fit.cost_after,
        candidates: 0,
        tries: Vec::new(),
        pruned: Vec::new(),
        pruned_components: 0,
        plain_before: f64::NAN,
        plain_after: f64::NAN,
        evaluations: 0,
        components_before: n0,
        components_after: n0,
    };
    let Some(plain) = plain_model(points, fit_opts, fit.spacing, opts.plain_truncate) else {
        return report;
    };
    let Some(d0) = plain.cost(root) else {
        return report;
    };
    report.plain_before = d0;
    report.plain_after = d0;
    let mut queue = candidates(choices, opts.min_prob);
    report.candidates = queue.len();
    let sub_opts = FitOptions {
        max_evaluations: opts.evaluations,
        ..fit_opts.clone()
    };
    while report.tries.len() < opts.max_tries && !queue.is_empty() {
        let (p, from, to, prob) = queue.remove(0);
        // the node must still be what the classifier saw (an accepted change above
        // it removes its candidates, so this holds; checked all the same)
        if root.at(&p).map(|n| n.node_type() as usize) != Some(from) {
            continue;
        }
        // a row read from the cloud stays whole
        if kept.iter().any(|k| under(k, &p) || under(&p, k)) {
            continue;
        }
        let mut t = SearchTry {
            path: p.clone(),
            from: TYPE_NAMES[from],
            to: TYPE_NAMES[to],
            prob,
            cost: None,
            plain: None,
            accepted: false,
            note: None,
        };
        let mut f2 = forced.clone();
        f2.insert(p.clone(), to);
        let dec = match decode_forced(heads, root_code, decode_opts, &f2) {
            Ok(d) => d,
            Err(e) => {
                t.note = Some(format!("decoding: {e}"));
                report.tries.push(t);
                continue;
            }
        };
        let mut alt = dec.root;
        if let Some((lo, hi)) = fit_opts.bounds {
            clamp_to_box(&mut alt, lo, hi);
        }
        let Some(sub) = alt.at(&p) else {
            t.note = Some("the alternative decode has no node at this path".into());
            report.tries.push(t);
            continue;
        };
        let mut cand = root.clone();
        if let Some(slot) = cand.at_mut(&p) {
            *slot = sub.clone();
        }
        match fit_subtree(&mut cand, points, &p, Some(fit.spacing), &sub_opts, &[]) {
            Ok(r) => {
                report.evaluations += r.evaluations;
                t.cost = Some(r.cost_after);
                t.plain = plain.cost(&cand);
                let closer = t.plain.is_some_and(|d| d < report.plain_after - 1e-12);
                if r.cost_after < report.cost_after - 1e-12 && closer {
                    t.accepted = true;
                    report.cost_after = r.cost_after;
                    report.plain_after = t.plain.unwrap_or(report.plain_after);
                    *root = cand;
                    forced.insert(p.clone(), to);
                    // the old subtree's candidates go, the new one's come
                    queue.retain(|c| !under(&c.0, &p));
                    let fresh: Vec<Choice> = dec
                        .choices
                        .into_iter()
                        .filter(|c| c.path != p && under(&c.path, &p))
                        .collect();
                    queue.extend(candidates(&fresh, opts.min_prob));
                    queue.sort_by(|a, b| b.3.total_cmp(&a.3).then_with(|| a.0.cmp(&b.0)));
                }
            }
            Err(e) => t.note = Some(format!("fitting: {e}")),
        }
        report.tries.push(t);
    }
    if opts.prune {
        prune_pass(
            root,
            points,
            fit_opts,
            &plain,
            opts.prune_support,
            kept,
            &mut report,
        );
    }
    report.components_after = component_count(root) as usize;
    report
}

/// The plain distance `D`: `J` without the price per component, the model's
/// distances untruncated, the cloud's truncated at `truncate`.
pub(crate) fn plain_model(
    points: &[[f64; 3]],
    fit_opts: &FitOptions,
    spacing: f64,
    truncate: f64,
) -> Option<CostModel> {
    let plain_opts = FitOptions {
        component_cost: 0.0,
        ..fit_opts.clone()
    };
    CostModel::new(points, &plain_opts, spacing, truncate)
        .ok()
        .map(CostModel::with_model_untruncated)
}

/// The plain distance `D` of [`SearchOptions::plain_truncate`] between the tree and
/// the cloud (the fit's thinning, `spacing` from its [`FitReport`]), the judge the
/// search keeps changes by; `None` when the tree does not assemble. Trees fitted to
/// the same cloud compare by it. Trees fitted to crops of different boxes compare by
/// it on the crops together (recon's box judge): each on its own crop, a box too
/// narrow looks closer for the members it crops away.
pub fn plain_distance(
    root: &Node,
    points: &[[f64; 3]],
    fit_opts: &FitOptions,
    spacing: f64,
    truncate: f64,
) -> Option<f64> {
    plain_model(points, fit_opts, spacing, truncate)?.cost(root)
}

/// `root` without the subtrees at `removed` (a split with a removed child becomes
/// its other child; a node whose only child is removed goes too); `None` when
/// nothing is left.
fn without(n: &Node, at: &str, removed: &BTreeSet<String>) -> Option<Node> {
    if removed.contains(at) {
        return None;
    }
    match n {
        Node::Split(l, r) => {
            let l = without(l, &path::child(at, "0"), removed);
            let r = without(r, &path::child(at, "1"), removed);
            match (l, r) {
                (Some(l), Some(r)) => Some(Node::split(l, r)),
                (Some(x), None) | (None, Some(x)) => Some(x),
                (None, None) => None,
            }
        }
        Node::Similar(c, p) => {
            without(c, &path::child(at, "s"), removed).map(|c| Node::similar(c, *p))
        }
        Node::Shape(_) => Some(n.clone()),
    }
}

fn split_children(n: &Node, at: &str, out: &mut Vec<String>) {
    match n {
        Node::Split(l, r) => {
            let (a, b) = (path::child(at, "0"), path::child(at, "1"));
            split_children(l, &a, out);
            split_children(r, &b, out);
            out.push(a);
            out.push(b);
        }
        Node::Similar(c, _) => split_children(c, &path::child(at, "s"), out),
        Node::Shape(_) => {}
    }
}

/// Removes, most helpful first, the children of splits (none holding or inside a
/// subtree of `kept`) whose removal lowers `D`
/// and that explain at most `support` of the cloud (see
/// [`SearchOptions::prune_support`]): every removal is ranked by `D` without it
/// alone, then checked in turn against the tree with the removals kept so far (the
/// support of all removals together, against the tree before pruning).
fn prune_pass(
    root: &mut Node,
    points: &[[f64; 3]],
    fit_opts: &FitOptions,
    cm: &CostModel,
    support: f64,
    kept: &[String],
    report: &mut SearchReport,
) {
    let mut cur = report.plain_after;
    let within = fit_opts.truncate;
    let mut cands = Vec::new();
    split_children(root, path::ROOT, &mut cands);
    cands.retain(|q| !kept.iter().any(|k| under(k, q) || under(q, k)));
    let Some((_, reference)) = cm.cost_and_distances(root) else {
        return;
    };
    let Some(alone) = cm.without_each(root, &cands, &reference, within) else {
        return;
    };
    report.evaluations += 1 + cands.len();
    let mut ranked: Vec<(f64, String)> = alone
        .into_iter()
        .zip(cands)
        .filter(|((c, lost), _)| *c < cur - 1e-12 && *lost <= support)
        .map(|((c, _), q)| (c, q))
        .collect();
    ranked.sort_by(|a, b| a.0.total_cmp(&b.0).then_with(|| a.1.cmp(&b.1)));
    let mut removed: BTreeSet<String> = BTreeSet::new();
    let mut best: Option<Node> = None;
    for (_, q) in ranked {
        if removed.iter().any(|r| under(&q, r)) {
            continue;
        }
        let mut trial = removed.clone();
        trial.insert(q.clone());
        let Some(t) = without(root, path::ROOT, &trial) else {
            continue;
        };
        report.evaluations += 1;
        if let Some((c, d)) = cm.cost_and_distances(&t) {
            if c < cur - 1e-12 && unexplained(&reference, &d, within) <= support {
                cur = c;
                removed = trial;
                best = Some(t);
            }
        }
    }
    report.plain_after = cur;
    if let Some(t) = best {
        let before = component_count(root) as usize;
        *root = t;
        report.pruned_components = before - component_count(root) as usize;
        report.pruned = removed.into_iter().collect();
        // the fit's cost of what is left
        if let Some(c) = CostModel::new(points, fit_opts, cm.spacing(), fit_opts.truncate)
            .ok()
            .and_then(|m| m.cost(root))
        {
            report.cost_after = c;
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::decode::{decode, HeadError, IrregularOutput};
    use crate::fit::{fit_to_points, surface_points};
    use crate::node::{Leaf, Shape};
    use crate::{assemble, AssembleOptions, LocalFrame};
    use bridgerecon_geom::Cuboid;

    /// A model whose codes are `[node id, 0]`: the root (0) is a split with
    /// probability `p_split` (else a shape); a split's children are 1 and 2; every
    /// shape is a cuboid: node 0 → `whole`, 1 → `left`, 2 → `right`.
    struct Toy {
        p_split: f32,
        whole: [f32; 8],
        left: [f32; 8],
        right: [f32; 8],
    }
    impl HeadRunner for Toy {
        fn code_dim(&self) -> usize {
            2
        }
        fn node_cls(&mut self, codes: &[f32]) -> Result<Vec<[f32; 3]>, HeadError> {
            let l = (self.p_split / (1.0 - self.p_split)).ln();
            Ok(codes
                .chunks(2)
                .map(|c| {
                    if c[0] == 0.0 {
                        [l, -20.0, 0.0]
                    } else {
                        [-20.0, -20.0, 0.0]
                    }
                })
                .collect())
        }
        fn split(&mut self, codes: &[f32]) -> Result<(Vec<f32>, Vec<f32>), HeadError> {
            let n = codes.len() / 2;
            Ok(([1.0, 0.0].repeat(n), [2.0, 0.0].repeat(n)))
        }
        fn similar(&mut self, _: &[f32]) -> Result<(Vec<f32>, Vec<[f32; 16]>), HeadError> {
            Err("no similar nodes here".into())
        }
        fn shape_cls(&mut self, codes: &[f32]) -> Result<Vec<[f32; 3]>, HeadError> {
            Ok(vec![[1.0, 0.0, 0.0]; codes.len() / 2])
        }
        fn cuboid(&mut self, codes: &[f32]) -> Result<Vec<[f32; 8]>, HeadError> {
            Ok(codes
                .chunks(2)
                .map(|c| match c[0] as usize {
                    0 => self.whole,
                    1 => self.left,
                    _ => self.right,
                })
                .collect())
        }
        fn cylinder(&mut self, _: &[f32]) -> Result<Vec<[f32; 7]>, HeadError> {
            Err("no cylinders here".into())
        }
        fn irregular(&mut self, _: &[f32]) -> Result<Vec<IrregularOutput>, HeadError> {
            Err("no irregular shapes here".into())
        }
    }

    const DECK: [f32; 8] = [-1.5, 0.0, 0.0, 1.5, 0.0, 0.0, 0.2, 0.1];
    const NEAR: [f32; 8] = [-1.45, 0.02, 0.0, 1.5, 0.02, 0.0, 0.2, 0.1];
    const STRAY: [f32; 8] = [-0.5, 0.0, 0.8, 0.5, 0.0, 0.8, 0.1, 0.1];

    fn cloud(cuboids: &[[f32; 8]]) -> Vec<[f64; 3]> {
        let mut pts = Vec::new();
        for c in cuboids {
            let v = c.map(f64::from);
            let s = Shape::Cuboid(Cuboid {
                a: [v[0], v[1], v[2]],
                b: [v[3], v[4], v[5]],
                w: v[6],
                h: v[7],
            });
            surface_points(&s, 0.01, 100_000, &mut pts);
        }
        pts
    }

    /// Decodes, fits, searches; returns the tree, the fit's and the search's reports.
    fn run(toy: &mut Toy, points: &[[f64; 3]]) -> (Node, FitReport, SearchReport) {
        run_with(toy, points, true, &[])
    }

    /// The classifier says split (0.6) where the cloud holds one deck: the runner-up
    /// (a shape, 0.4) is tried, fits the cloud better and is kept.
    #[test]
    fn an_unsure_split_becomes_the_shape_the_cloud_holds() {
        let mut toy = Toy {
            p_split: 0.6,
            whole: NEAR,
            left: NEAR,
            right: STRAY,
        };
        let pts = cloud(&[DECK]);
        let (root, fit, r) = run(&mut toy, &pts);
        assert_eq!(r.candidates, 1);
        assert_eq!(r.tries.len(), 1);
        let t = &r.tries[0];
        assert_eq!((t.path.as_str(), t.from, t.to), ("/", "split", "shape"));
        assert!((t.prob - 0.4).abs() < 1e-5, "{}", t.prob);
        assert!(t.accepted, "{r:?}");
        assert!(matches!(
            root,
            Node::Shape(Leaf {
                shape: Shape::Cuboid(_),
                ..
            })
        ));
        assert_eq!((r.components_before, r.components_after), (2, 1));
        assert!(r.cost_after < fit.cost_after, "{r:?}");
        assert_eq!(r.cost_before, fit.cost_after);
        // the reported cost is the tree's: the fit of the result at the same spacing
        let again = fit_subtree(
            &mut root.clone(),
            &pts,
            "/",
            Some(fit.spacing),
            &FitOptions {
                max_evaluations: 1,
                ..FitOptions::default()
            },
            &[],
        )
        .unwrap();
        assert!((again.cost_before - r.cost_after).abs() < 1e-12);
        // a row read from the cloud inside the node (its right part): the node is
        // not tried, nor the part pruned
        let (root, _, k) = run_with(&mut toy, &pts, true, &["/1".to_string()]);
        assert!(k.tries.is_empty() && k.pruned.is_empty(), "{k:?}");
        assert!(matches!(root, Node::Split(..)));
    }

    /// When the cloud holds both parts, the shape alternative costs more and the
    /// fitted split stays as it was.
    #[test]
    fn a_worse_alternative_is_not_kept() {
        let mut toy = Toy {
            p_split: 0.6,
            whole: NEAR,
            left: NEAR,
            right: STRAY,
        };
        let pts = cloud(&[DECK, STRAY]);
        let code = [0.0, 0.0];
        let dec = decode(&mut toy, &code, &DecodeOptions::default()).unwrap();
        let mut fitted = dec.root.clone();
        let fopts = FitOptions {
            max_evaluations: 300,
            ..FitOptions::default()
        };
        fit_to_points(&mut fitted, &pts, &fopts).unwrap();
        let (root, fit, r) = run(&mut toy, &pts);
        assert_eq!(r.tries.len(), 1);
        assert!(!r.tries[0].accepted, "{r:?}");
        assert!(r.tries[0].cost.unwrap() > fit.cost_after);
        assert_eq!(root, fitted);
        assert_eq!(r.cost_after, r.cost_before);
        // the judge the search used is the one recon compares boxes by
        let d = plain_distance(&root, &pts, &fopts, fit.spacing, 0.25).unwrap();
        assert_eq!(d, r.plain_before);
        assert_eq!(d, r.plain_after);
        let n = assemble(&root, &LocalFrame::default(), &AssembleOptions::exact())
            .unwrap()
            .len();
        assert_eq!(n, 2);
    }

    /// A confident classifier gives no candidates: nothing is tried; a part that
    /// explains no point is then pruned, and the cost is the pruned tree's.
    #[test]
    fn a_sure_classifier_is_not_second_guessed_but_a_stray_part_is_pruned() {
        let mut toy = Toy {
            p_split: 0.9,
            whole: NEAR,
            left: NEAR,
            right: STRAY,
        };
        let pts = cloud(&[DECK]);
        let (root, fit, r) = run(&mut toy, &pts);
        assert_eq!((r.candidates, r.tries.len()), (0, 0));
        assert_eq!(r.pruned, ["/1"]);
        assert_eq!(
            (r.components_before, r.components_after, r.pruned_components),
            (2, 1, 1)
        );
        assert!(r.plain_after < r.plain_before, "{r:?}");
        assert!(r.cost_after < r.cost_before);
        let Node::Shape(Leaf {
            shape: Shape::Cuboid(c),
            ..
        }) = &root
        else {
            panic!("{root:?}")
        };
        assert!(
            (c.a[0] + 1.5).abs() < 0.06 && (c.b[0] - 1.5).abs() < 0.06,
            "{c:?}"
        );
        let cm = CostModel::new(
            &pts,
            &FitOptions::default(),
            fit.spacing,
            FitOptions::default().truncate,
        )
        .unwrap();
        assert!((cm.cost(&root).unwrap() - r.cost_after).abs() < 1e-12);
        // without pruning the tree stays as fitted
        let (off_root, _, off) = run_with(&mut toy, &pts, false, &[]);
        assert!(off.pruned.is_empty());
        assert_eq!(off.cost_after, off.cost_before);
        assert!(matches!(off_root, Node::Split(..)));
        // the stray part read from the cloud (a row recon set), or the whole tree
        // holding it: kept
        for kept in ["/1", "/"] {
            let (kept_root, _, k) = run_with(&mut toy, &pts, true, &[kept.to_string()]);
            assert!(k.pruned.is_empty(), "{kept}: {k:?}");
            assert_eq!((k.components_before, k.components_after), (2, 2));
            assert!(matches!(kept_root, Node::Split(..)));
        }
        // a row elsewhere does not keep it
        let (_, _, k) = run_with(&mut toy, &pts, true, &["/0".to_string()]);
        assert_eq!(k.pruned, ["/1"]);
    }

    fn run_with(
        toy: &mut Toy,
        points: &[[f64; 3]],
        prune: bool,
        kept: &[String],
    ) -> (Node, FitReport, SearchReport) {
        let code = [0.0, 0.0];
        let dopts = DecodeOptions::default();
        let dec = decode(toy, &code, &dopts).unwrap();
        let mut root = dec.root;
        let fopts = FitOptions {
            max_evaluations: 300,
            ..FitOptions::default()
        };
        let fit = fit_to_points(&mut root, points, &fopts).unwrap();
        let r = search_structure(
            toy,
            &code,
            &dopts,
            &dec.choices,
            &mut BTreeMap::new(),
            &mut root,
            points,
            &fopts,
            &fit,
            &SearchOptions {
                prune,
                ..SearchOptions::default()
            },
            kept,
        );
        (root, fit, r)
    }

    #[test]
    fn without_drops_subtrees_and_collapses_their_splits() {
        let leaf = |x: f64| {
            Node::shape(Cuboid {
                a: [x, 0.0, 0.0],
                b: [x + 0.1, 0.0, 0.0],
                w: 0.1,
                h: 0.1,
            })
        };
        let t = Node::split(
            leaf(0.0),
            Node::split(
                Node::similar(
                    leaf(1.0),
                    crate::SimilarParams::Translate1D {
                        count: 3,
                        distance: 0.2,
                        dir: [1.0, 0.0, 0.0],
                    },
                ),
                leaf(2.0),
            ),
        );
        let set = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<BTreeSet<_>>();
        assert_eq!(without(&t, "/", &set(&["/1"])), Some(leaf(0.0)));
        assert_eq!(
            without(&t, "/", &set(&["/1/0/s"])),
            Some(Node::split(leaf(0.0), leaf(2.0)))
        );
        assert_eq!(without(&t, "/", &set(&["/0", "/1"])), None);
        assert_eq!(without(&t, "/", &set(&[])), Some(t.clone()));
        let mut c = Vec::new();
        split_children(&t, "/", &mut c);
        assert_eq!(c, ["/1/0", "/1/1", "/0", "/1"]);
    }

    /// A post that stands on points but runs far past them: `D` alone (support
    /// 1) drops it, with the few points it explains; the default support keeps it.
    #[test]
    fn a_part_that_explains_points_is_not_pruned() {
        let cub = |c: [f32; 8]| {
            let v = c.map(f64::from);
            Node::shape(Cuboid {
                a: [v[0], v[1], v[2]],
                b: [v[3], v[4], v[5]],
                w: v[6],
                h: v[7],
            })
        };
        const POST: [f32; 8] = [0.0, 0.0, 0.0, 0.0, 0.0, 0.6, 0.05, 0.05];
        const LONG_POST: [f32; 8] = [0.0, 0.0, 0.0, 0.0, 0.0, 3.0, 0.05, 0.05];
        let pts = cloud(&[DECK, POST]);
        let tree = Node::split(cub(DECK), cub(LONG_POST));
        let fopts = FitOptions::default();
        let cm = CostModel::new(&pts, &fopts, 0.01, 0.25)
            .unwrap()
            .with_model_untruncated();
        let d0 = cm.cost(&tree).unwrap();
        let prune = |support: f64| {
            let mut root = tree.clone();
            let mut r = SearchReport {
                cost_before: 0.0,
                cost_after: 0.0,
                candidates: 0,
                tries: Vec::new(),
                pruned: Vec::new(),
                pruned_components: 0,
                plain_before: d0,
                plain_after: d0,
                evaluations: 0,
                components_before: 2,
                components_after: 2,
            };
            prune_pass(&mut root, &pts, &fopts, &cm, support, &[], &mut r);
            (root, r)
        };
        // what the post alone explains: its points above the deck
        let (_, reference) = cm.cost_and_distances(&tree).unwrap();
        let (_, without_post) = cm.cost_and_distances(&cub(DECK)).unwrap();
        let lost = unexplained(&reference, &without_post, fopts.truncate);
        let support = SearchOptions::default().prune_support;
        assert!(lost > support && lost < 0.3, "{lost}");
        let (gone, r) = prune(1.0);
        assert_eq!(r.pruned, ["/1"]);
        assert!(r.plain_after < d0);
        assert_eq!(gone, cub(DECK));
        let (kept, r) = prune(support);
        assert!(r.pruned.is_empty(), "{r:?}");
        assert_eq!(r.plain_after, d0);
        assert_eq!(kept, tree);
    }
}
