//! Scene checks: is this a house an agent can actually live in?
//!
//! Everything is judged against the largest walkable component (across
//! floors, through stairs): a room, an object or a floor that cannot be
//! reached from it is a problem. The procedural generator's property test
//! and the ProcTHOR importer call [`check_scene`].

use serde::Serialize;

use crate::scene::Scene;

use super::ground::GroundTruth;

/// One thing wrong with a scene.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "problem", rename_all = "snake_case")]
pub enum Problem {
    /// The room has no navigable cell at all (too small, or filled).
    RoomNotNavigable { floor: usize, room: String },
    /// The room's navigable cells are all cut off from the main walkable area.
    RoomUnreachable { floor: usize, room: String },
    /// No navigable cell sees the object from within the goal radius.
    ObjectGoalEmpty { floor: usize, object: String },
    /// The object's goal region is cut off from the main walkable area.
    ObjectUnreachable { floor: usize, object: String },
    /// The floor has no navigable cell joined to the main walkable area.
    FloorNotJoined { floor: usize },
    /// The stair's steps do not join walkable floor at both ends.
    StairNotJoined { stair: String },
}

impl std::fmt::Display for Problem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Problem::RoomNotNavigable { floor, room } => write!(f, "floor {floor} room '{room}' has no navigable cell"),
            Problem::RoomUnreachable { floor, room } => {
                write!(f, "floor {floor} room '{room}' cannot be reached on foot")
            }
            Problem::ObjectGoalEmpty { floor, object } => {
                write!(f, "floor {floor} object '{object}' has an empty goal region")
            }
            Problem::ObjectUnreachable { floor, object } => {
                write!(f, "floor {floor} object '{object}' cannot be reached on foot")
            }
            Problem::FloorNotJoined { floor } => write!(f, "floor {floor} is not joined to the rest of the house"),
            Problem::StairNotJoined { stair } => write!(f, "stair '{stair}' does not join walkable floor at both ends"),
        }
    }
}

/// The result of [`check_scene`].
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct CheckReport {
    /// Every problem found, floors in order; empty for a good scene.
    pub problems: Vec<Problem>,
    /// Cells in the largest walkable component, over all floors.
    pub main_component_cells: usize,
    /// Navigable cells in total, over all floors.
    pub navigable_cells: usize,
}

impl CheckReport {
    /// No problems.
    pub fn is_ok(&self) -> bool {
        self.problems.is_empty()
    }
}

impl std::fmt::Display for CheckReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.problems.is_empty() {
            return write!(f, "ok");
        }
        let parts: Vec<String> = self.problems.iter().map(|p| p.to_string()).collect();
        write!(f, "{}", parts.join("; "))
    }
}

/// List what is wrong with `scene`, whose ground truth is `gt`.
pub fn check_scene(scene: &Scene, gt: &GroundTruth) -> CheckReport {
    let graph = gt.graph();
    let (comp, sizes) = graph.components();
    let navigable_cells: usize = sizes.iter().sum();
    let main = sizes.iter().enumerate().max_by_key(|&(_, s)| *s).map(|(i, _)| i as u32);
    let in_main = |floor: usize, index: usize| main.is_some_and(|m| comp[graph.node(floor, index)] == m);
    let n = gt.geometry().len();
    let mut problems = Vec::new();

    for (fi, floor) in scene.floors.iter().enumerate() {
        let layers = gt.floor(fi);
        let nav = layers.navigable();
        let rooms = layers.rooms();
        let mut has_nav = vec![false; floor.rooms.len()];
        let mut reached = vec![false; floor.rooms.len()];
        let mut floor_joined = false;
        for i in 0..n {
            if !nav[i] {
                continue;
            }
            let joined = in_main(fi, i);
            floor_joined |= joined;
            let r = rooms[i] as usize;
            if r > 0 {
                has_nav[r - 1] = true;
                reached[r - 1] |= joined;
            }
        }
        for (ri, room) in floor.rooms.iter().enumerate() {
            if !has_nav[ri] {
                problems.push(Problem::RoomNotNavigable {
                    floor: fi,
                    room: room.id.clone(),
                });
            } else if !reached[ri] {
                problems.push(Problem::RoomUnreachable {
                    floor: fi,
                    room: room.id.clone(),
                });
            }
        }
        if !floor_joined && !floor.rooms.is_empty() {
            problems.push(Problem::FloorNotJoined { floor: fi });
        }
    }

    for (k, (fi, obj)) in scene.objects().enumerate() {
        let Some(region) = gt.goal_region(k) else { continue };
        if region.is_empty() {
            problems.push(Problem::ObjectGoalEmpty {
                floor: fi,
                object: obj.id.clone(),
            });
        } else if !region.cells.iter().any(|&c| in_main(fi, c as usize)) {
            problems.push(Problem::ObjectUnreachable {
                floor: fi,
                object: obj.id.clone(),
            });
        }
    }

    for (si, stair) in scene.stairs.iter().enumerate() {
        let lower = gt.floor(stair.lower_floor);
        let steps_joined = (0..n).any(|i| lower.stairs()[i] as usize == si + 1 && in_main(stair.lower_floor, i));
        if !steps_joined || !gt.stair_linked(si) {
            problems.push(Problem::StairNotJoined {
                stair: stair.id.clone(),
            });
        }
    }

    CheckReport {
        problems,
        main_component_cells: main.map_or(0, |m| sizes[m as usize]),
        navigable_cells,
    }
}
