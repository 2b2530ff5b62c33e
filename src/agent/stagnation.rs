//! The stagnation review: what the agent gathers when a walk to one PoI has
//! gone on too long, and the ban that follows a yes (or no coverage).
//!
//! The reference images of a PoI are the memory views whose bird's-eye
//! frustum, clipped by the obstacles as mapped now, reaches the PoI's own
//! cell. Fewer than two of them means the robot never got a proper look at
//! where it is trying to go, however long it walked: it is stuck, and the
//! PoI is banned without a question (except a stair PoI, whose cell at the
//! stair's edge views rarely reach: it is asked about with what there is).
//! Otherwise the memory complement (the
//! greedy maximum coverage of a [`REVIEW_RADIUS`] disk around the PoI) keeps
//! at most `max_views - 1` of them, and the policy gets the agent's map
//! first, then those views.
//!
//! Markers: the PoI under review is 1. The nearest other PoI (not a stair,
//! farther than `r_ban` from it and not banned) is 2, when there is one: it
//! is what the target rule compares the PoI with, so it is drawn, on the map
//! always and in a view where that view shows it. Nothing else is numbered.

use image::RgbImage;

use super::decision::{ImageSource, PoiKind};
use super::markers;
use super::memory::{disk_cells, greedy_max_coverage};
use super::navigator::Agent;
use super::poi::{Poi, dist};

/// Radius of the disk around a PoI that its review's views should cover
/// together, metres: the PoI and the floor just around it.
pub(super) const REVIEW_RADIUS: f32 = 1.5;

/// Side of the review map, pixels.
const REVIEW_MAP_SIZE: u32 = 480;

/// Fewest reference images for which the policy is asked (fewer: banned).
pub(super) const MIN_REFERENCES: usize = 2;

/// How far a ban's disk stays from the robot and from Stair PoIs, metres
/// (the robot's radius and a cell or two).
const BAN_CLEARANCE: f32 = 0.4;

/// The smallest ban disk, metres: the PoI's own surroundings.
const MIN_BAN_RADIUS: f32 = 0.5;

/// One image of a review before its markers are drawn.
#[derive(Debug, Clone)]
pub(super) struct Picture {
    pub image: RgbImage,
    pub source: ImageSource,
    /// `(number, (col, row))` of each marker to draw on it.
    pub markers: Vec<(u32, (f32, f32))>,
}

impl Picture {
    /// The image as the policy sees it, its markers drawn.
    pub fn drawn(mut self) -> RgbImage {
        markers::draw_markers(&mut self.image, &self.markers);
        self.image
    }
}

/// What a stagnation review found.
#[derive(Debug, Clone)]
pub(super) enum Review {
    /// Fewer than [`MIN_REFERENCES`] views reach the PoI's cell.
    Stuck { references: usize },
    /// Ask: the numbered PoIs (the one under review first) and the images,
    /// the map first.
    Ask {
        pois: Vec<(u32, Poi)>,
        pictures: Vec<Picture>,
    },
}

impl Agent {
    /// Is a stagnation review due after this step toward the current PoI?
    /// When the steps toward it exceed `t_stuck`, and again each time they
    /// exceed another `t_stuck` while it was kept.
    pub(super) fn review_due(&self) -> bool {
        self.steps_toward > self.config.t_stuck.saturating_mul(self.reviews + 1)
    }

    /// Gather what a stagnation review of `poi` shows (see the module docs).
    pub(super) fn stagnation_review(&self, poi: &Poi) -> Review {
        let map = self.map();
        let g = *map.geometry();
        let level = map.level_z();
        let is_obstacle = |i: usize| map.is_obstacle(i);
        let Some(cell) = g.index_of(poi.point) else {
            return Review::Stuck { references: 0 };
        };
        // the PoI's cell is target 0, its surroundings the rest
        let mut targets = vec![cell];
        targets.extend(disk_cells(&g, poi.point, REVIEW_RADIUS));
        let (views, sets) = self.memory.coverage(&g, &is_obstacle, &targets, level);
        let (references, sets): (Vec<usize>, Vec<Vec<u32>>) =
            views.into_iter().zip(sets).filter(|(_, set)| set.contains(&0)).unzip();
        // A stair PoI stands where the mapped floor meets the stair, a cell
        // the frustums, clipped at the stair's edge, rarely reach: too few
        // references there say nothing about being stuck, so it is asked
        // about with what there is (the climb has its own failure handling).
        if references.len() < MIN_REFERENCES && poi.kind != PoiKind::Stair {
            return Review::Stuck {
                references: references.len(),
            };
        }
        let k = self.config.max_views.saturating_sub(1).max(1);
        let chosen: Vec<usize> = greedy_max_coverage(&sets, k)
            .into_iter()
            .map(|i| references[i])
            .collect();

        let (here, _) = self.here();
        let other = self
            .pois
            .iter()
            .filter(|p| p.floor == self.floor && p.id != poi.id && p.kind != PoiKind::Stair)
            .filter(|p| dist(p.point, poi.point) > self.config.r_ban && !map.is_banned(p.point))
            .min_by(|a, b| dist(a.point, here).total_cmp(&dist(b.point, here)));
        let mut pois = vec![(1, poi.clone())];
        pois.extend(other.map(|p| (2, p.clone())));

        let points: Vec<(u32, [f32; 2])> = pois.iter().map(|(n, p)| (*n, p.point)).collect();
        let review_map = self.review_map(&points, REVIEW_MAP_SIZE);
        let mut pictures = vec![Picture {
            image: review_map.image,
            source: ImageSource::Map,
            markers: review_map.markers,
        }];
        for v in chosen {
            let view = &self.memory.views()[v];
            let shown = points
                .iter()
                .filter_map(|&(n, p)| {
                    let at = markers::marker_point(p, level);
                    markers::shows(view, &g, &is_obstacle, at, self.config.marker_edge_margin).map(|px| (n, px))
                })
                .collect();
            pictures.push(Picture {
                image: view.image(),
                source: ImageSource::View {
                    step: view.step,
                    pose: view.pose,
                },
                markers: shown,
            });
        }
        Review::Ask { pois, pictures }
    }

    /// Ban `poi`: a disk of `r_ban` around it becomes impassable and every
    /// other PoI of the floor in it is dropped, with `poi` itself. The disk
    /// stops short of the robot and of the floor's Stair PoIs (never below
    /// [`MIN_BAN_RADIUS`]): a ban the robot stands in leaves it no path
    /// anywhere, and one over a stair leaves no way off the floor.
    pub(super) fn ban(&mut self, poi: &Poi) {
        let floor = self.floor;
        let (here, _) = self.here();
        let clear = self
            .pois
            .iter()
            .filter(|p| p.floor == floor && p.kind == PoiKind::Stair && p.id != poi.id)
            .map(|p| p.point)
            .chain(std::iter::once(here))
            .map(|p| dist(p, poi.point) - BAN_CLEARANCE)
            .fold(self.config.r_ban, f32::min);
        let r = clear.max(MIN_BAN_RADIUS);
        self.floors[floor].map.ban_disk(poi.point, r);
        self.pois
            .retain(|p| p.floor != floor || p.id == poi.id || dist(p.point, poi.point) > r);
        self.pois.remove(poi.id);
        self.stats.bans += 1;
    }
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeSet;

    use super::*;
    use crate::agent::map::synthetic::BoxWorld;
    use crate::agent::navigator::Mode;
    use crate::agent::prompts::{IMAGE_TAG, Prompts};
    use crate::agent::{
        AgentConfig, Body, CameraPose, Choice, Colour, Command, Decision, Intrinsics, Observation, Policy, Reply, Task,
    };

    const START: [f32; 2] = [2.0, 3.5];
    const START_YAW: f32 = 0.3;

    /// Records every decision; answers stagnation reviews with `ban`,
    /// selections with their first marker.
    struct Recorder {
        ban: bool,
        asked: Vec<Decision>,
    }

    impl Policy for Recorder {
        fn decide(&mut self, d: &Decision) -> Reply {
            self.asked.push(d.clone());
            Reply::of(match d.task {
                Task::FrontierSelect | Task::StairSelect => Choice::Select(d.candidates[0].marker),
                _ => Choice::YesNo(self.ban),
            })
        }
    }

    /// The agent of the two-room world after `n` observations at the start,
    /// turning left 30 degrees between them (its opening turn). The colour
    /// image varies across the picture, so a marker always changes pixels.
    fn agent_after(n: usize) -> Agent {
        let world = BoxWorld::two_rooms();
        let body = Body::default();
        let k = Intrinsics::from_hfov(160, 120, 79.0, 0.5, 5.0);
        let rgb: Vec<u8> = (0..160 * 120 * 3).map(|i| (i % 251) as u8).collect();
        let mut depth = Vec::new();
        let mut agent = Agent::new(
            AgentConfig::default(),
            body,
            crate::scene::Category::Bed,
            Prompts::builtin(),
        );
        let mut policy = Recorder {
            ban: false,
            asked: Vec::new(),
        };
        let mut yaw = START_YAW;
        for _ in 0..n {
            let pose = CameraPose {
                position: [START[0], START[1], body.camera_height],
                yaw,
                pitch: 0.0,
            };
            world.render_depth(&k, &pose, &mut depth);
            let obs = Observation {
                rgb: Colour::Pixels {
                    rgb: &rgb,
                    intrinsics: k,
                },
                depth: &depth,
                pose,
                intrinsics: k,
                detections: &[],
            };
            assert_eq!(
                agent.act(&obs, &mut policy),
                Command::TurnLeft,
                "still in the opening turn"
            );
            yaw += 30f32.to_radians();
        }
        agent
    }

    /// Forget the PoIs the agent made itself (frontiers of its opening
    /// turn), so that a test's own PoIs are the only alternatives.
    fn clear_pois(agent: &mut Agent) {
        let ids: Vec<u32> = agent.pois.iter().map(|p| p.id).collect();
        for id in ids {
            agent.pois.remove(id);
        }
    }

    fn add_poi(agent: &mut Agent, point: [f32; 2]) -> Poi {
        let id = agent.pois.add(Poi {
            id: 0,
            kind: PoiKind::Frontier,
            point,
            floor: agent.floor,
            object: None,
            stair_direction: 0,
            heading: 0.0,
            axis_origin: point,
            facing: 0.0,
            created: agent.step,
        });
        agent.pois.get(id).unwrap().clone()
    }

    /// `d` metres from the start along the heading of the `k`-th view.
    fn ahead_of_view(k: usize, d: f32) -> [f32; 2] {
        let yaw = START_YAW + k as f32 * 30f32.to_radians();
        [START[0] + d * yaw.cos(), START[1] + d * yaw.sin()]
    }

    /// Every marker number a prompt names: the numbers in each clause that
    /// says "marker" (up to the next full stop, semicolon or line end).
    fn named_markers(prompt: &str) -> BTreeSet<u32> {
        let lower = prompt.to_lowercase();
        let mut out = BTreeSet::new();
        for (i, _) in lower.match_indices("marker") {
            let clause = lower[i..].split(['.', ';', '\n']).next().unwrap_or_default();
            for number in clause.split(|c: char| !c.is_ascii_digit()).filter(|s| !s.is_empty()) {
                out.insert(number.parse().unwrap());
            }
        }
        out
    }

    /// Ask about `poi` and check the decision against the review it came
    /// from: every named marker drawn somewhere, the map first and labelled
    /// so, the views unchanged memory views but for their markers.
    fn check_asked(agent: &mut Agent, poi: &Poi, want_markers: &[u32]) -> Decision {
        let Review::Ask { pois, pictures } = agent.stagnation_review(poi) else {
            panic!("expected a question")
        };
        let mut policy = Recorder {
            ban: false,
            asked: Vec::new(),
        };
        assert!(!agent.ask_stagnation_ban(poi, &mut policy));
        assert_eq!(policy.asked.len(), 1);
        let d = policy.asked.pop().unwrap();
        assert_eq!(d.task, Task::StagnationBan);
        let markers: Vec<u32> = d.candidates.iter().map(|c| c.marker).collect();
        assert_eq!(markers, want_markers);
        assert_eq!(pois.iter().map(|(n, _)| *n).collect::<Vec<_>>(), want_markers);
        assert_eq!(d.candidates[0].point, poi.point, "candidate 0 is the PoI under review");

        // the map is the first image, and the prompt's first image line says so
        assert_eq!(d.sources[0], ImageSource::Map);
        assert!(d.sources[1..].iter().all(|s| matches!(s, ImageSource::View { .. })));
        let first_tag = d.prompt.find(IMAGE_TAG).unwrap();
        let line = d.prompt[..first_tag].rsplit('\n').next().unwrap();
        assert_eq!(line, "Map: ", "{}", d.prompt);
        assert!(d.prompt.contains("Map is the robot's own floor plan"));
        assert!(d.images.len() >= 2 && d.images.len() <= agent.config.max_views);

        // the images are the review's pictures with their markers drawn,
        // and a marker changes the picture
        assert_eq!(pictures.len(), d.images.len());
        let mut drawn = BTreeSet::new();
        for (i, p) in pictures.iter().enumerate() {
            assert_eq!(p.source, d.sources[i]);
            assert_eq!(p.clone().drawn(), d.images[i], "image {i}");
            assert_eq!(p.markers.is_empty(), p.image == d.images[i], "image {i}");
            if let ImageSource::View { step, .. } = p.source {
                let view = agent.memory.views().iter().find(|v| v.step == step).unwrap();
                assert_eq!(view.image(), p.image, "view {i} is a memory view");
            }
            drawn.extend(p.markers.iter().map(|m| m.0));
        }
        let mut on_map: Vec<u32> = pictures[0].markers.iter().map(|m| m.0).collect();
        on_map.sort_unstable();
        assert_eq!(on_map, want_markers, "the map numbers every candidate");
        assert!(
            pictures[1..].iter().any(|p| p.markers.iter().any(|m| m.0 == 1)),
            "a reference view shows the PoI under review"
        );

        // the prompt names exactly the markers drawn
        let named = named_markers(&d.prompt);
        assert_eq!(named, drawn, "{}", d.prompt);
        assert_eq!(named, want_markers.iter().copied().collect::<BTreeSet<_>>());
        d
    }

    #[test]
    fn agent_stagnation_prompt_names_only_the_markers_drawn() {
        let mut agent = agent_after(12);
        clear_pois(&mut agent);
        let poi = add_poi(&mut agent, ahead_of_view(9, 3.0));
        // in the second room, behind the wall: on the map only
        let other = add_poi(&mut agent, [8.5, 2.0]);
        let d = check_asked(&mut agent, &poi, &[1, 2]);
        assert_eq!(d.candidates[1].point, other.point);
        // nothing drawn as 2 once the other PoI is gone: the prompt does not name it
        agent.pois.remove(other.id);
        let d = check_asked(&mut agent, &poi, &[1]);
        assert!(
            !d.prompt.contains("marker 2") && !d.prompt.contains("1, 2"),
            "{}",
            d.prompt
        );
        // a banned place is no alternative either
        let banned = add_poi(&mut agent, [8.5, 2.0]);
        agent.floors[0].map.ban_disk(banned.point, 0.5);
        check_asked(&mut agent, &poi, &[1]);
        assert_eq!(agent.stats.decisions.get("stagnation_ban"), Some(&3));
        assert_eq!((agent.stats.bans, agent.stats.auto_bans), (0, 0));
    }

    #[test]
    fn agent_stagnation_bans_without_asking_below_two_reference_views() {
        // one view has seen the spot: stuck, banned without a question
        let mut agent = agent_after(1);
        let poi = add_poi(&mut agent, ahead_of_view(0, 2.5));
        let near = add_poi(&mut agent, ahead_of_view(0, 1.0));
        let far = add_poi(&mut agent, [8.5, 2.0]);
        assert!(matches!(agent.stagnation_review(&poi), Review::Stuck { references: 1 }));
        let mut policy = Recorder {
            ban: false,
            asked: Vec::new(),
        };
        assert!(agent.ask_stagnation_ban(&poi, &mut policy));
        assert!(policy.asked.is_empty(), "an automatic ban asks nothing");
        assert_eq!((agent.stats.bans, agent.stats.auto_bans), (1, 1));
        assert!(agent.stats.decisions.is_empty());
        assert!(agent.map().is_banned(poi.point));
        assert!(agent.pois.get(poi.id).is_none() && agent.pois.get(near.id).is_none());
        assert!(agent.pois.get(far.id).is_some(), "PoIs beyond r_ban stay");

        // a spot no view reaches (off behind the wall) is banned too
        let hidden = add_poi(&mut agent, [8.5, 6.0]);
        assert!(matches!(
            agent.stagnation_review(&hidden),
            Review::Stuck { references: 0 }
        ));
        // but a stair PoI there is asked about (its cell at the stair's edge
        // is rarely reached by a view): never banned unasked
        let mut stair = hidden.clone();
        stair.kind = PoiKind::Stair;
        assert!(matches!(agent.stagnation_review(&stair), Review::Ask { .. }));

        // two views of it: the policy is asked, and its yes bans
        let mut agent = agent_after(2);
        let poi = add_poi(&mut agent, ahead_of_view(0, 2.5));
        assert!(matches!(agent.stagnation_review(&poi), Review::Ask { .. }));
        let mut policy = Recorder {
            ban: true,
            asked: Vec::new(),
        };
        assert!(agent.ask_stagnation_ban(&poi, &mut policy));
        assert_eq!(policy.asked.len(), 1);
        assert_eq!((agent.stats.bans, agent.stats.auto_bans), (1, 0));
        assert!(agent.map().is_banned(poi.point));
    }

    #[test]
    fn agent_stagnation_review_once_past_t_stuck_then_every_t_stuck() {
        let mut agent = agent_after(12);
        agent.config.t_stuck = 3;
        let poi = add_poi(&mut agent, ahead_of_view(9, 3.0));
        agent.mode = Mode::GoTo { poi: poi.id };
        let mut policy = Recorder {
            ban: false,
            asked: Vec::new(),
        };
        let mut reviewed_at = Vec::new();
        for _ in 0..10 {
            let before = policy.asked.len();
            assert!(agent.go_to(poi.id, &mut policy).is_some(), "the walk goes on");
            if policy.asked.len() > before {
                reviewed_at.push(agent.steps_toward);
            }
        }
        assert_eq!(reviewed_at, vec![4, 7, 10]);
        assert_eq!(agent.reviews, 3);
    }

    /// The pixel is on the path's colour ramp (pale blue to dark blue), and
    /// where on it: 0 at the first step, 1 at the latest.
    fn trail_shade(px: &image::Rgb<u8>) -> Option<f32> {
        let [r, g, b] = px.0.map(f32::from);
        let t = ((140.0 - r) / 130.0).clamp(0.0, 1.0);
        let want = [140.0 - 130.0 * t, 190.0 - 165.0 * t, 255.0 - 105.0 * t];
        ([r, g, b].iter().zip(want).all(|(v, w)| (v - w).abs() <= 3.0)).then_some(t)
    }

    /// The example review map of docs/agent.md (`docs/img/stagnation-map.png`
    /// when `PIGEON_DOC_IMG_DIR` names `docs/img`): after the opening turn the
    /// robot walks east, then south toward a spot by the inner wall, stands
    /// about 20 steps at one place (turning to and fro, as a robot that
    /// cannot get on does), and goes on a little. The PoI under review is
    /// the spot it was heading for; the alternative is in the other room.
    #[test]
    fn agent_stagnation_review_map_shows_the_path_the_lingering_and_the_markers() {
        let mut agent = agent_after(12);
        let world = BoxWorld::two_rooms();
        let body = Body::default();
        let k = Intrinsics::from_hfov(160, 120, 79.0, 0.5, 5.0);
        let rgb: Vec<u8> = (0..160 * 120 * 3).map(|i| (i % 251) as u8).collect();
        let mut depth = Vec::new();
        let mut policy = Recorder {
            ban: false,
            asked: Vec::new(),
        };
        // (point, yaw): east along y = 3.5, south along x = 4, the lingering
        // spot, then on toward the wall's corner
        let east = 0.0_f32;
        let south = -90f32.to_radians();
        let mut walk: Vec<([f32; 2], f32)> = (1..=8)
            .map(|i| ([START[0] + 0.25 * i as f32, START[1]], east))
            .collect();
        walk.extend((1..=4).map(|i| ([4.0, START[1] - 0.25 * i as f32], south)));
        let linger = [4.0, START[1] - 1.0];
        walk.extend((0..20).map(|i| (linger, south + if i % 2 == 0 { 0.5 } else { -0.5 })));
        walk.extend((1..=4).map(|i| ([4.0 + 0.2 * i as f32, linger[1] - 0.2 * i as f32], south)));
        for &(p, yaw) in &walk {
            let pose = CameraPose {
                position: [p[0], p[1], body.camera_height],
                yaw,
                pitch: 0.0,
            };
            world.render_depth(&k, &pose, &mut depth);
            let obs = Observation {
                rgb: Colour::Pixels {
                    rgb: &rgb,
                    intrinsics: k,
                },
                depth: &depth,
                pose,
                intrinsics: k,
                detections: &[],
            };
            agent.act(&obs, &mut policy);
        }
        assert_eq!(agent.trajectory.len(), 12 + walk.len());
        clear_pois(&mut agent);

        // the spot it was making for, seen on the way, and one in the other room
        let poi = add_poi(&mut agent, [4.3, 1.2]);
        let other = add_poi(&mut agent, [8.0, 4.6]);
        assert!(dist(poi.point, other.point) > agent.config.r_ban);
        let Review::Ask { pois, mut pictures } = agent.stagnation_review(&poi) else {
            panic!("expected a question: the walk looked at the spot")
        };
        assert_eq!(
            pois.iter().map(|(n, p)| (*n, p.id)).collect::<Vec<_>>(),
            vec![(1, poi.id), (2, other.id)]
        );
        let map = pictures.remove(0);
        assert_eq!(map.source, ImageSource::Map);
        assert_eq!(map.image.dimensions(), (REVIEW_MAP_SIZE, REVIEW_MAP_SIZE));
        assert_eq!(map.markers.iter().map(|m| m.0).collect::<Vec<_>>(), vec![1, 2]);

        // the path: many pixels on the ramp, from its pale start (the dot of
        // the 12 opening turns takes the shade of the last, 11 of 51 steps
        // in) to its dark end
        let shades: Vec<f32> = map.image.pixels().filter_map(trail_shade).collect();
        assert!(shades.len() > 500, "{} path pixels", shades.len());
        let (lo, hi) = shades.iter().fold((1f32, 0f32), |(lo, hi), &t| (lo.min(t), hi.max(t)));
        assert!(lo < 0.3 && hi > 0.8, "shades {lo} to {hi}");

        // the lingering spot is a big dot: a disk 9 px round it all on the
        // ramp (a cell passed once gets 3 px). Its pixel comes from the same
        // map with the spot as a third point (inside the seen area, so the
        // crop is the same picture).
        let with_spot = agent.review_map(&[(1, poi.point), (2, other.point), (3, linger)], REVIEW_MAP_SIZE);
        assert_eq!(with_spot.image, map.image, "the crop is unchanged");
        let (lx, ly) = with_spot.markers[2].1;
        let in_disk = |r: f32| {
            let (mut on, mut all) = (0, 0);
            for y in (ly - r) as u32..=(ly + r) as u32 {
                for x in (lx - r) as u32..=(lx + r) as u32 {
                    if (x as f32 - lx).powi(2) + (y as f32 - ly).powi(2) <= r * r {
                        all += 1;
                        on += usize::from(trail_shade(map.image.get_pixel(x, y)).is_some());
                    }
                }
            }
            on as f32 / all as f32
        };
        assert!(in_disk(9.0) > 0.95, "the lingering dot: {}", in_disk(9.0));

        // each marker is drawn where it is placed: mostly the marker's red
        let drawn = map.clone().drawn();
        let r = markers::marker_radius(REVIEW_MAP_SIZE);
        for &(n, (x, y)) in &map.markers {
            let (mut red, mut changed, mut all) = (0, 0, 0);
            for py in (y - r) as u32..=(y + r) as u32 {
                for px in (x - r) as u32..=(x + r) as u32 {
                    if (px as f32 - x).powi(2) + (py as f32 - y).powi(2) <= (r - 1.0).powi(2) {
                        all += 1;
                        changed += usize::from(drawn.get_pixel(px, py) != map.image.get_pixel(px, py));
                        red += usize::from(*drawn.get_pixel(px, py) == markers::MARKER_FILL);
                    }
                }
            }
            assert!(changed * 10 > all * 9, "marker {n}: {changed} of {all} pixels changed");
            assert!(red * 2 > all, "marker {n}: {red} of {all} pixels red");
        }

        let dir = std::env::var_os("PIGEON_DOC_IMG_DIR").map(std::path::PathBuf::from);
        let tmp = tempfile::tempdir().unwrap();
        let path = dir.as_deref().unwrap_or(tmp.path()).join("stagnation-map.png");
        drawn.save(&path).unwrap();
        assert_eq!(image::open(&path).unwrap().to_rgb8(), drawn);
    }
}
