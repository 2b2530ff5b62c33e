//! How exact the distance fields are (issue 13, item 3): in an open room
//! against the closed form, and on houses against an exact reference of our
//! own, the shortest path inside the navigable area taken as the union of
//! its cells' squares (a visibility graph over the area's corners; slow, for
//! tests only). Figures print with `--nocapture`; docs/benchmarks.md quotes
//! them.

use crate::truth_fixtures;

use std::path::Path;

use pigeon::scene::procedural::{ProceduralConfig, generate};
use pigeon::scene::procthor::{self, AssetDb};
use pigeon::scene::{Category, Object, Scene};
use pigeon::truth::{GroundTruth, TruthConfig};
use truth_fixtures::*;

fn gt(scene: &Scene) -> GroundTruth {
    GroundTruth::build(scene, &TruthConfig::default()).expect("ground truth builds")
}

/// Relative errors are judged where the true distance is at least this far
/// (metres): nearer the goal a millimetre is a large fraction.
const MIN_DISTANCE: f64 = 0.5;

/// Median, 90th percentile and largest of `errors` (relative, unsigned).
fn summary(errors: &mut [f64]) -> (f64, f64, f64) {
    assert!(!errors.is_empty());
    errors.sort_by(f64::total_cmp);
    let at = |q: f64| errors[((errors.len() - 1) as f64 * q).round() as usize];
    (at(0.5), at(0.9), errors[errors.len() - 1])
}

/// Distance from `p` to an object's footprint rectangle.
fn to_footprint(o: &Object, p: [f64; 2]) -> f64 {
    let (s, c) = (o.yaw as f64).sin_cos();
    let q = [p[0] - o.center[0] as f64, p[1] - o.center[1] as f64];
    let l = [q[0] * c + q[1] * s, -q[0] * s + q[1] * c];
    let dx = (l[0].abs() - o.size[0] as f64 * 0.5).max(0.0);
    let dy = (l[1].abs() - o.size[1] as f64 * 0.5).max(0.0);
    dx.hypot(dy)
}

/// The navigable cells of one floor as the union of their closed squares,
/// in cell units (cell `(i, j)` is the square `i..i+1` x `j..j+1`).
struct Area {
    w: i64,
    h: i64,
    nav: Vec<bool>,
}

impl Area {
    fn free(&self, i: i64, j: i64) -> bool {
        i >= 0 && j >= 0 && i < self.w && j < self.h && self.nav[(j * self.w + i) as usize]
    }

    /// Does the segment `a`-`b` stay inside the closed union of free
    /// squares? It may touch a blocked square's edge or corner, not enter it;
    /// a stretch running along a grid line needs a free square on one side.
    fn sees(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        const EPS: f64 = 1e-9;
        let on_line = |v: f64| (v - v.round()).abs() < EPS;
        if (b[0] - a[0]).abs() < EPS {
            let x = a[0];
            let (y0, y1) = (a[1].min(b[1]), a[1].max(b[1]));
            return (y0.floor() as i64..y1.ceil() as i64).all(|j| {
                let (lo, hi) = (y0.max(j as f64), y1.min(j as f64 + 1.0));
                hi - lo <= EPS
                    || if on_line(x) {
                        self.free(x.round() as i64 - 1, j) || self.free(x.round() as i64, j)
                    } else {
                        self.free(x.floor() as i64, j)
                    }
            });
        }
        let (p, q) = if a[0] < b[0] { (a, b) } else { (b, a) };
        let slope = (q[1] - p[1]) / (q[0] - p[0]);
        (p[0].floor() as i64..q[0].ceil() as i64).all(|i| {
            let (x0, x1) = (p[0].max(i as f64), q[0].min(i as f64 + 1.0));
            if x1 - x0 <= EPS {
                return true;
            }
            let (ya, yb) = (p[1] + slope * (x0 - p[0]), p[1] + slope * (x1 - p[0]));
            let (lo, hi) = (ya.min(yb), ya.max(yb));
            if hi - lo < EPS && on_line(lo) {
                return self.free(i, lo.round() as i64 - 1) || self.free(i, lo.round() as i64);
            }
            (lo.floor() as i64..=hi.ceil() as i64)
                .filter(|&j| lo < j as f64 + 1.0 - EPS && hi > j as f64 + EPS)
                .all(|j| self.free(i, j))
        })
    }

    /// Grid points where the free area turns a reflex corner (three free
    /// squares round it) or pinches (two free squares touching diagonally):
    /// the only places a shortest path inside the area bends.
    fn corners(&self) -> Vec<[f64; 2]> {
        let mut out = Vec::new();
        for j in 0..=self.h {
            for i in 0..=self.w {
                let f = [
                    self.free(i - 1, j - 1),
                    self.free(i, j - 1),
                    self.free(i - 1, j),
                    self.free(i, j),
                ];
                let n = f.iter().filter(|&&b| b).count();
                if n == 3 || (n == 2 && f[0] == f[3]) {
                    out.push([i as f64, j as f64]);
                }
            }
        }
        out
    }
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// The exact reference: metres from cell centres of one floor to the goal
/// regions of the objects `targets`, walking inside the navigable area.
/// A goal cell `c` stands for the disc of radius `goal_radius - |c, footprint|`
/// round its centre (inside the exact region), so the distance to the
/// region's edge, not to cell centres, is measured.
struct Reference {
    area: Area,
    cell: f64,
    origin: [f64; 2],
    /// Boundary goal cells: centre (cell units) and metres it lies inside the region.
    goals: Vec<([f64; 2], f64)>,
    corners: Vec<[f64; 2]>,
    /// Metres from each corner to the goal regions.
    corner_dist: Vec<f64>,
}

impl Reference {
    fn new(truth: &GroundTruth, scene: &Scene, floor: usize, category: Category) -> Reference {
        let layers = truth.floor(floor);
        let g = *layers.geometry();
        let area = Area {
            w: g.width as i64,
            h: g.height as i64,
            nav: layers.navigable().to_vec(),
        };
        let radius = truth.config().goal_radius as f64;
        let mut goals = Vec::new();
        for (k, (f, o)) in scene.objects().enumerate() {
            if f != floor || o.category != category {
                continue;
            }
            let cells = &truth.goal_region(k).expect("region").cells;
            let inside = |i: i64, j: i64| i >= 0 && j >= 0 && cells.binary_search(&((j * area.w + i) as u32)).is_ok();
            for &c in cells {
                let (i, j) = ((c as i64) % area.w, (c as i64) / area.w);
                if [(1, 0), (-1, 0), (0, 1), (0, -1)]
                    .iter()
                    .all(|&(di, dj)| inside(i + di, j + dj))
                {
                    continue;
                }
                // the region's edge here is its 1 m circle only if every
                // neighbour outside the region is beyond it; where a wall's
                // shadow or an obstacle cuts the region, measure to the centre
                let beyond = |i: i64, j: i64| {
                    let p = g.center_of_index((j * area.w + i) as usize);
                    to_footprint(o, [p[0] as f64, p[1] as f64]) > radius
                };
                let edge_is_circle = [(1, 0), (-1, 0), (0, 1), (0, -1)]
                    .iter()
                    .all(|&(di, dj)| inside(i + di, j + dj) || beyond(i + di, j + dj));
                let centre = g.center_of_index(c as usize);
                let depth = radius - to_footprint(o, [centre[0] as f64, centre[1] as f64]);
                let depth = if edge_is_circle { depth.max(0.0) } else { 0.0 };
                goals.push(([i as f64 + 0.5, j as f64 + 0.5], depth));
            }
        }
        let corners = area.corners();
        let mut r = Reference {
            area,
            cell: g.cell as f64,
            origin: [g.origin[0] as f64, g.origin[1] as f64],
            goals,
            corner_dist: Vec::new(),
            corners,
        };
        r.corner_dist = r.settle_corners();
        r
    }

    /// Metres from a point (cell units) straight to the goal regions it sees.
    fn direct(&self, p: [f64; 2]) -> f64 {
        self.goals
            .iter()
            .filter(|(c, _)| self.area.sees(p, *c))
            .map(|&(c, depth)| (dist(p, c) * self.cell - depth).max(0.0))
            .fold(f64::INFINITY, f64::min)
    }

    /// Dijkstra over the corners, every mutually visible pair an edge.
    fn settle_corners(&self) -> Vec<f64> {
        let n = self.corners.len();
        let mut d: Vec<f64> = self.corners.iter().map(|&c| self.direct(c)).collect();
        let mut done = vec![false; n];
        for _ in 0..n {
            let Some(u) = (0..n)
                .filter(|&i| !done[i] && d[i].is_finite())
                .min_by(|&a, &b| d[a].total_cmp(&d[b]))
            else {
                break;
            };
            done[u] = true;
            for v in 0..n {
                let via = d[u] + dist(self.corners[u], self.corners[v]) * self.cell;
                if !done[v] && via < d[v] && self.area.sees(self.corners[u], self.corners[v]) {
                    d[v] = via;
                }
            }
        }
        d
    }

    /// Metres from the centre of cell `(i, j)` to the goal regions; infinite
    /// where none is reached.
    fn at(&self, i: usize, j: usize) -> f64 {
        let p = [i as f64 + 0.5, j as f64 + 0.5];
        let via = self
            .corners
            .iter()
            .zip(&self.corner_dist)
            .filter(|&(_, &d)| d.is_finite())
            .filter(|&(&c, _)| self.area.sees(p, c))
            .map(|(&c, &d)| d + dist(p, c) * self.cell)
            .fold(f64::INFINITY, f64::min);
        via.min(self.direct(p))
    }

    fn world(&self, i: usize, j: usize) -> [f32; 2] {
        [
            (self.origin[0] + (i as f64 + 0.5) * self.cell) as f32,
            (self.origin[1] + (j as f64 + 0.5) * self.cell) as f32,
        ]
    }
}

/// Relative errors of the field against the reference on every `stride`-th
/// navigable cell of floor 0 that the reference puts at least
/// [`MIN_DISTANCE`] from a goal; also checks both agree on reachability.
fn house_errors(scene: &Scene, category: Category, stride: usize) -> Vec<f64> {
    let truth = gt(scene);
    let reference = Reference::new(&truth, scene, 0, category);
    let layers = truth.floor(0);
    let g = *layers.geometry();
    let mut errors = Vec::new();
    for (k, i) in (0..g.len()).filter(|&i| layers.navigable()[i]).enumerate() {
        if k % stride != 0 {
            continue;
        }
        let (c, r) = (i % g.width, i / g.width);
        let want = reference.at(c, r);
        let got = truth.distance_to(category, 0, reference.world(c, r));
        match got {
            None => assert!(
                want.is_infinite(),
                "{}: {category} unreached at {i}, reference {want}",
                scene.id
            ),
            Some(d) if want.is_finite() => {
                if want >= MIN_DISTANCE {
                    errors.push((d as f64 - want).abs() / want);
                }
            }
            Some(d) => panic!(
                "{}: {category} at {i} is {d} m, the reference cannot reach it",
                scene.id
            ),
        }
    }
    errors
}

fn fixture(name: &str) -> Scene {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets/procthor-fixtures");
    let assets = AssetDb::load(&dir.join("test-asset-database.json")).expect("fixture asset database");
    procthor::import_file(&dir.join(name), &assets)
        .unwrap_or_else(|e| panic!("{e}"))
        .remove(0)
}

/// Named `truth` so `cargo test truth` selects these tests.
mod truth {
    use super::*;

    #[test]
    fn open_room_distances_are_within_half_a_percent_of_the_closed_form() {
        let (w, goal) = (8.0f32, [4.0f32, 4.0]);
        let scene = open_room(w, w, goal);
        let truth = gt(&scene);
        let plant = &scene.floors[0].objects[0];
        let radius = truth.config().goal_radius as f64;
        // points on a 7 cm lattice, which the 5 cm cells never line up with,
        // so the query lands anywhere inside its cell
        let mut errors = Vec::new();
        let mut signed = 0.0;
        let steps = (w / 0.07) as usize;
        for a in 0..steps {
            for b in 0..steps {
                let p = [0.013 + a as f32 * 0.07, 0.029 + b as f32 * 0.07];
                let want = to_footprint(plant, [p[0] as f64, p[1] as f64]) - radius;
                if want < MIN_DISTANCE || !truth.is_navigable(0, p) {
                    continue;
                }
                let d = truth.distance_to(Category::Plant, 0, p).expect("reachable") as f64;
                errors.push((d - want).abs() / want);
                signed += (d - want) / want;
            }
        }
        let bias = signed / errors.len() as f64;
        let (median, p90, worst) = summary(&mut errors);
        eprintln!(
            "open 8 m room, {} points: median {:.3} %, p90 {:.3} %, worst {:.3} %, mean signed {:.3} %",
            errors.len(),
            median * 100.0,
            p90 * 100.0,
            worst * 100.0,
            bias * 100.0
        );
        assert!(errors.len() > 5000);
        assert!(median <= 0.005, "median {median}");
        assert!(worst <= 0.02, "worst {worst}");
    }

    #[test]
    fn the_reference_is_exact_in_the_open_and_round_a_wall() {
        // open room: the reference against the closed form
        let scene = open_room(6.0, 6.0, [3.0, 3.0]);
        let truth = gt(&scene);
        let reference = Reference::new(&truth, &scene, 0, Category::Plant);
        let plant = &scene.floors[0].objects[0];
        for (c, r) in [(20, 20), (90, 30), (40, 100), (100, 100)] {
            let p = reference.world(c, r);
            let want = to_footprint(plant, [p[0] as f64, p[1] as f64]) - 1.0;
            let got = reference.at(c, r);
            assert!((got - want).abs() < 2e-3, "({c}, {r}): {got} vs {want}");
        }
        // a wall between: the reference goes round, never through
        let scene = wall_corner([7.0, 2.0]);
        let truth = gt(&scene);
        let reference = Reference::new(&truth, &scene, 0, Category::Plant);
        let i = truth.geometry().index_of([3.0, 3.0]).expect("on the grid");
        let through = (4.0f64.powi(2) + 1.0).sqrt() - 1.05;
        let gw = truth.geometry().width;
        let round = reference.at(i % gw, i / gw);
        assert!(round > through + 3.0, "{round} vs {through}");
    }

    #[test]
    fn house_distances_are_within_one_percent_of_the_exact_reference() {
        let mut all = Vec::new();
        let mut cases: Vec<(Scene, Category)> = Vec::new();
        for seed in [3u64, 8] {
            let cfg = ProceduralConfig {
                floors: Some(1),
                ..ProceduralConfig::default()
            };
            let scene = generate(seed, &cfg);
            for cat in [Category::Bed, Category::Toilet] {
                cases.push((scene.clone(), cat));
            }
        }
        cases.push((fixture("four_rooms.json"), Category::Bed));
        cases.push((fixture("four_rooms.json"), Category::Toilet));
        cases.push((fixture("l_room.json"), Category::Chair));
        cases.push((fixture("l_corner_turned.json"), Category::Bed));
        for (scene, cat) in &cases {
            let mut errors = house_errors(scene, *cat, 7);
            if errors.is_empty() {
                continue;
            }
            let n = errors.len();
            all.extend_from_slice(&errors);
            let (median, p90, worst) = summary(&mut errors);
            eprintln!(
                "{} {cat}: {n} cells, median {:.3} %, p90 {:.3} %, worst {:.3} %",
                scene.id,
                median * 100.0,
                p90 * 100.0,
                worst * 100.0
            );
        }
        let (median, p90, worst) = summary(&mut all);
        eprintln!(
            "all houses, {} cells: median {:.3} %, p90 {:.3} %, worst {:.3} %",
            all.len(),
            median * 100.0,
            p90 * 100.0,
            worst * 100.0
        );
        assert!(all.len() > 3000, "{}", all.len());
        assert!(median <= 0.01, "median {median}");
        assert!(p90 <= 0.03, "p90 {p90}");
    }
}
