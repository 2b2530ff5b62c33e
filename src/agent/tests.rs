//! The whole agent on a synthetic two-room world: a tiny kinematic robot
//! (forward 0.25 m unless a box is within its radius, turns of 30 degrees)
//! with an analytic depth camera and no detector, so the agent can only
//! explore. It must leave the start room through the door.

use super::map::synthetic::BoxWorld;
use super::*;

/// Answers every selection with its first marker and every yes/no with no.
struct FirstChoice {
    asked: Vec<Task>,
}

impl Policy for FirstChoice {
    fn decide(&mut self, decision: &Decision) -> Reply {
        self.asked.push(decision.task);
        assert_eq!(decision.images.len(), decision.sources.len());
        assert_eq!(
            decision.prompt.matches("<image>").count(),
            decision.images.len(),
            "{}",
            decision.prompt
        );
        let choice = match decision.task {
            Task::FrontierSelect | Task::StairSelect => Choice::Select(decision.candidates[0].marker),
            Task::ObjectConfirm => Choice::Confirm(Confirm::False),
            Task::FloorSwitch | Task::StagnationBan => Choice::YesNo(false),
        };
        Reply::of(choice)
    }
}

fn blocked(world: &BoxWorld, p: [f32; 2]) -> bool {
    let r = 0.18;
    [[0.0, 0.0], [r, 0.0], [-r, 0.0], [0.0, r], [0.0, -r]]
        .iter()
        .any(|d| world.occupied([p[0] + d[0], p[1] + d[1]], 0.05))
}

#[test]
fn agent_explores_through_the_door_of_a_two_room_world() {
    let world = BoxWorld::two_rooms();
    let body = Body::default();
    let k = Intrinsics::from_hfov(160, 120, 79.0, 0.5, 5.0);
    let rgb = vec![128u8; 160 * 120 * 3];
    let mut depth = Vec::new();
    let (mut pos, mut yaw) = ([2.0f32, 3.5f32], 0.3f32);
    let mut agent = Agent::new(
        AgentConfig::default(),
        body,
        crate::scene::Category::Bed,
        prompts::Prompts::builtin(),
    );
    let mut policy = FirstChoice { asked: Vec::new() };
    let mut max_x = pos[0];
    let mut stopped = false;
    for _ in 0..300 {
        let pose = CameraPose {
            position: [pos[0], pos[1], body.camera_height],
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
        match agent.act(&obs, &mut policy) {
            Command::MoveForward => {
                let next = [pos[0] + 0.25 * yaw.cos(), pos[1] + 0.25 * yaw.sin()];
                if !blocked(&world, next) {
                    pos = next;
                }
            }
            Command::TurnLeft => yaw += 30f32.to_radians(),
            Command::TurnRight => yaw -= 30f32.to_radians(),
            Command::LookUp | Command::LookDown => {}
            Command::Stop => {
                stopped = true;
                break;
            }
        }
        max_x = max_x.max(pos[0]);
    }
    assert!(
        max_x > 5.5,
        "the agent never went through the door (max x {max_x}); asked {:?}",
        policy.asked
    );
    assert!(policy.asked.contains(&Task::FrontierSelect), "asked {:?}", policy.asked);
    assert!(agent.stats().frontier_pois_made >= 2);
    // nothing to find here: it either explores until the steps run out or
    // stops with nothing left, never claiming a target
    if stopped {
        assert_eq!(agent.end(), Some(AgentEnd::NothingLeft));
    }
}
