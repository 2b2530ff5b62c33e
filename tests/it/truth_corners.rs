//! Goal regions at L-shaped wall corners (issue 13, item 1): no goal cell
//! lies in a room the object is not in unless the object is seen from it
//! through a door opening. The pattern that leaked: two walls meet in an L,
//! a room wraps round the outside of the corner, and a bed stands 2.5 cm
//! from the inside of the corner, its footprint overlapping the wall bands
//! by less than a cell.

use crate::truth_fixtures;

use std::path::{Path, PathBuf};

use pigeon::scene::procedural::{ProceduralConfig, generate};
use pigeon::scene::procthor::{self, AssetDb};
use pigeon::scene::{Category, Object, OpeningKind, Scene};
use pigeon::truth::{GroundTruth, TruthConfig};
use truth_fixtures::*;

fn gt(scene: &Scene) -> GroundTruth {
    GroundTruth::build(scene, &TruthConfig::default()).expect("ground truth builds")
}

/// The footprint point nearest to `p` (the same closest point the goal
/// region's sight line runs to).
fn nearest_on_footprint(o: &Object, p: [f32; 2]) -> [f32; 2] {
    let (s, c) = o.yaw.sin_cos();
    let q = [p[0] - o.center[0], p[1] - o.center[1]];
    let l = [q[0] * c + q[1] * s, -q[0] * s + q[1] * c];
    let (hx, hy) = (o.size[0] * 0.5, o.size[1] * 0.5);
    let k = [l[0].clamp(-hx, hx), l[1].clamp(-hy, hy)];
    [o.center[0] + k[0] * c - k[1] * s, o.center[1] + k[0] * s + k[1] * c]
}

/// Does the segment `a`-`b` meet the rectangle `u0..u1` along the unit
/// direction `d` from `origin`, `-h..h` across it? (Liang-Barsky clipping.)
fn segment_meets_rect(a: [f32; 2], b: [f32; 2], origin: [f32; 2], d: [f32; 2], (u0, u1): (f32, f32), h: f32) -> bool {
    let local = |p: [f32; 2]| {
        let q = [p[0] - origin[0], p[1] - origin[1]];
        [q[0] * d[0] + q[1] * d[1], -q[0] * d[1] + q[1] * d[0]]
    };
    let (la, lb) = (local(a), local(b));
    let (mut t0, mut t1) = (0.0f32, 1.0f32);
    for (k, lo, hi) in [(0, u0, u1), (1, -h, h)] {
        let delta = lb[k] - la[k];
        if delta.abs() < 1e-9 {
            if la[k] < lo || la[k] > hi {
                return false;
            }
            continue;
        }
        let (ta, tb) = ((lo - la[k]) / delta, (hi - la[k]) / delta);
        t0 = t0.max(ta.min(tb));
        t1 = t1.min(ta.max(tb));
    }
    t0 <= t1
}

/// Does the straight line from `a` to `b` pass through a door opening of
/// `floor`?
fn through_a_door(scene: &Scene, floor: usize, a: [f32; 2], b: [f32; 2]) -> bool {
    scene.floors[floor].walls.iter().any(|w| {
        let len = w.length();
        let d = [(w.b[0] - w.a[0]) / len, (w.b[1] - w.a[1]) / len];
        w.openings.iter().filter(|o| o.kind == OpeningKind::Door).any(|o| {
            let span = (o.start.min(o.end), o.start.max(o.end));
            segment_meets_rect(a, b, w.a, d, span, w.thickness * 0.5)
        })
    })
}

/// Goal cells of object `k` (position in `Scene::objects()`): how many lie
/// in the object's own room and how many in another room, seen through a
/// door. Panics, naming the cells, when any lies in another room without a
/// door on its sight line.
fn audit(scene: &Scene, truth: &GroundTruth, k: usize) -> (usize, usize) {
    let (floor, object) = scene.objects().nth(k).expect("object index");
    let region = truth.goal_region(k).expect("goal region");
    let layers = truth.floor(floor);
    let g = layers.geometry();
    let Some(own) = g
        .index_of([object.center[0], object.center[1]])
        .map(|i| layers.rooms()[i])
    else {
        return (0, 0);
    };
    let (mut inside, mut through) = (0, 0);
    let mut leaks = Vec::new();
    for &cell in &region.cells {
        let p = g.center_of_index(cell as usize);
        let room = layers.rooms()[cell as usize];
        if own == 0 || room == own || room == 0 {
            inside += 1;
        } else if through_a_door(scene, floor, p, nearest_on_footprint(object, p)) {
            through += 1;
        } else {
            leaks.push(p);
        }
    }
    assert!(
        leaks.is_empty(),
        "{}: {} goal cells of '{}' lie in another room with no door on their sight line, e.g. {:?}",
        scene.id,
        leaks.len(),
        object.id,
        &leaks[..leaks.len().min(4)]
    );
    (inside, through)
}

/// `p` turned by `angle` about the origin, as `rotated` turns scenes.
fn turn(p: [f32; 2], angle: f32) -> [f32; 2] {
    let (s, c) = angle.sin_cos();
    [p[0] * c - p[1] * s, p[0] * s + p[1] * c]
}

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets/procthor-fixtures")
}

/// Points of the wrapping room C near the corner (5, 5): outside it
/// diagonally, and 0.4 m from the bed through the wall x = 5.
const OUTSIDE: [[f32; 2]; 3] = [[5.32, 5.32], [5.375, 4.0], [3.5, 5.375]];

/// Named `truth` so `cargo test truth` selects these tests.
mod truth {
    use super::*;

    #[test]
    fn goal_regions_stay_inside_an_l_corner_at_any_angle() {
        for bed_deg in [0.0f32, 20.0] {
            for house_deg in [0.0f32, 30.0, 45.0, 117.0] {
                let angle = house_deg.to_radians();
                let scene = rotated(l_corner(bed_deg.to_radians(), true, false), angle);
                let truth = gt(&scene);
                let (inside, through) = audit(&scene, &truth, 0);
                let case = format!("bed {bed_deg} deg, house {house_deg} deg");
                assert!(inside > 500, "{case}: {inside} goal cells");
                assert_eq!(through, 0, "{case}: no door is within a metre of the bed");
                // C is reached from the bed only through B: door C-B at
                // x 6.6..7.5, door A-B at x 0.6..1.5, about 10 m or more
                for p in OUTSIDE {
                    let d = truth
                        .distance_to(Category::Bed, 0, turn(p, angle))
                        .unwrap_or_else(|| panic!("{case}: {p:?} reaches the bed through the doors"));
                    assert!(
                        d > 8.0,
                        "{case}: {p:?} is {d} m from the bed; the walk through the doors is longer"
                    );
                }
            }
        }
    }

    #[test]
    fn a_room_with_no_door_to_the_bed_stays_unreachable() {
        for bed_deg in [0.0f32, 20.0] {
            for house_deg in [0.0f32, 45.0] {
                let angle = house_deg.to_radians();
                let scene = rotated(l_corner(bed_deg.to_radians(), false, false), angle);
                let truth = gt(&scene);
                audit(&scene, &truth, 0);
                let field = truth.distance_field(Category::Bed);
                let layers = truth.floor(0);
                let c_room = 2; // room index 1 ("c") + 1
                let mut cells = 0;
                for i in 0..layers.geometry().len() {
                    if layers.navigable()[i] && layers.rooms()[i] == c_room {
                        cells += 1;
                        let d = field.cell(0, i);
                        assert!(
                            d.is_none(),
                            "bed {bed_deg} deg, house {house_deg} deg: {:?} in the doorless room is {d:?} m from the bed",
                            layers.geometry().center_of_index(i)
                        );
                    }
                }
                assert!(cells > 5000, "{cells}");
            }
        }
    }

    #[test]
    fn a_door_within_a_metre_lets_the_bed_be_seen_through_it() {
        for bed_deg in [0.0f32, 20.0] {
            let scene = l_corner(bed_deg.to_radians(), true, true);
            let truth = gt(&scene);
            let (inside, through) = audit(&scene, &truth, 0);
            assert!(
                inside > 500 && through > 0,
                "bed {bed_deg} deg: {inside} in A, {through} through the door"
            );
            // the corner itself stays shut: the diagonal outside point is
            // not next to the bed (it walks round through the door at y 3..3.9)
            let d = truth.distance_to(Category::Bed, 0, OUTSIDE[0]).expect("reachable");
            assert!(d > 0.8, "bed {bed_deg} deg: {d}");
        }
    }

    #[test]
    fn procthor_houses_with_an_l_corner_keep_the_bed_in_its_room() {
        let assets = AssetDb::load(&fixtures().join("test-asset-database.json")).expect("fixture asset database");
        for name in ["l_corner.json", "l_corner_turned.json"] {
            let mut scenes = procthor::import_file(&fixtures().join(name), &assets).unwrap_or_else(|e| panic!("{e}"));
            let scene = scenes.remove(0);
            let truth = gt(&scene);
            let bed = scene
                .objects()
                .position(|(_, o)| o.category == Category::Bed)
                .expect("a bed");
            let (inside, through) = audit(&scene, &truth, bed);
            assert!(inside > 500 && through == 0, "{name}: {inside} / {through}");
            for p in OUTSIDE {
                let d = truth
                    .distance_to(Category::Bed, 0, p)
                    .expect("reachable through the doors");
                assert!(d > 8.0, "{name}: {p:?} is {d} m from the bed");
            }
            for k in 0..scene.objects().count() {
                audit(&scene, &truth, k);
            }
        }
    }

    #[test]
    fn procedural_houses_have_no_goal_cell_behind_a_wall() {
        let mut objects = 0;
        for (seed, floors) in [(1u64, 1u32), (2, 2), (3, 1), (4, 3), (5, 1), (6, 2)] {
            let cfg = ProceduralConfig {
                floors: Some(floors),
                ..ProceduralConfig::default()
            };
            let scene = generate(seed, &cfg);
            let truth = gt(&scene);
            for k in 0..scene.objects().count() {
                audit(&scene, &truth, k);
                objects += 1;
            }
        }
        assert!(objects > 100, "{objects}");
    }
}
