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
            Task::StairType => Choice::Stair(crate::reward::StairWay::Up),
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

/// Answers every confirmation with `answer` and records what it was shown.
struct Confirmer {
    answer: Confirm,
    asked: Vec<(Task, usize)>,
}

impl Policy for Confirmer {
    fn decide(&mut self, decision: &Decision) -> Reply {
        self.asked.push((decision.task, decision.images.len()));
        let choice = match decision.task {
            Task::FrontierSelect | Task::StairSelect => Choice::Select(decision.candidates[0].marker),
            Task::ObjectConfirm => Choice::Confirm(self.answer),
            Task::FloorSwitch | Task::StagnationBan => Choice::YesNo(false),
            Task::StairType => Choice::Stair(crate::reward::StairWay::Up),
        };
        Reply::of(choice)
    }
}

/// The agent at the two-room world's start after `views` identical
/// observations, each with one bed detection at `confidence` on the middle
/// of the image; the policy answers confirmations with `answer`.
fn seeing_a_bed(confidence: f32, answer: Confirm, views: usize) -> (Agent, Confirmer) {
    seeing_a_bed_with(AgentConfig::default(), confidence, answer, views)
}

fn seeing_a_bed_with(config: AgentConfig, confidence: f32, answer: Confirm, views: usize) -> (Agent, Confirmer) {
    let world = BoxWorld::two_rooms();
    let body = Body::default();
    let k = Intrinsics::from_hfov(160, 120, 79.0, 0.5, 5.0);
    let rgb = vec![128u8; 160 * 120 * 3];
    let mut depth = Vec::new();
    let pose = CameraPose {
        position: [2.0, 3.5, body.camera_height],
        yaw: 0.3,
        pitch: 0.0,
    };
    world.render_depth(&k, &pose, &mut depth);
    let bed = Detection {
        label: Label::Object(crate::scene::Category::Bed),
        confidence,
        mask: Mask {
            x0: 70,
            y0: 50,
            width: 20,
            height: 20,
            bits: vec![true; 400],
        },
    };
    let mut agent = Agent::new(config, body, crate::scene::Category::Bed, prompts::Prompts::builtin());
    let mut policy = Confirmer {
        answer,
        asked: Vec::new(),
    };
    for _ in 0..views {
        let obs = Observation {
            rgb: Colour::Pixels {
                rgb: &rgb,
                intrinsics: k,
            },
            depth: &depth,
            pose,
            intrinsics: k,
            detections: std::slice::from_ref(&bed),
        };
        agent.act(&obs, &mut policy);
    }
    (agent, policy)
}

#[test]
fn agent_confirms_a_suspect_in_view_passively_once_with_the_current_view() {
    // a bed between tau_sus and tau_target: one question about the current view
    let (agent, policy) = seeing_a_bed(0.5, Confirm::True, 3);
    assert_eq!(policy.asked, vec![(Task::ObjectConfirm, 1)], "asked once, one image");
    assert_eq!(
        (agent.stats().passive_confirmations, agent.stats().active_confirmations),
        (1, 0)
    );
    assert!(agent.has_target(), "True confirms it: the bed is the target");
    let bed = agent.objects().objects().next().unwrap();
    assert_eq!(bed.state(), objects::ObjectState::Confirmed);

    // False rejects it, and the same bed is never asked about again
    let (agent, policy) = seeing_a_bed(0.5, Confirm::False, 3);
    assert_eq!(policy.asked, vec![(Task::ObjectConfirm, 1)]);
    assert!(!agent.has_target());
    let bed = agent.objects().objects().next().unwrap();
    assert_eq!(bed.state(), objects::ObjectState::Rejected);

    // above tau_target it is a target without a question (until the robot is beside it)
    let (agent, policy) = seeing_a_bed(0.8, Confirm::False, 2);
    assert!(
        policy.asked.iter().all(|(t, _)| *t != Task::ObjectConfirm),
        "{:?}",
        policy.asked
    );
    assert!(agent.has_target());
    // below tau_sus nothing is asked
    let (_, policy) = seeing_a_bed(0.2, Confirm::True, 2);
    assert!(
        policy.asked.iter().all(|(t, _)| *t != Task::ObjectConfirm),
        "{:?}",
        policy.asked
    );
}

#[test]
fn agent_passive_confirmation_can_be_turned_off() {
    let config = AgentConfig {
        passive_confirmation: false,
        ..AgentConfig::default()
    };
    let (agent, policy) = seeing_a_bed_with(config, 0.5, Confirm::True, 3);
    assert!(
        policy.asked.iter().all(|(t, _)| *t != Task::ObjectConfirm),
        "{:?}",
        policy.asked
    );
    assert_eq!(agent.stats().passive_confirmations, 0);
    assert!(!agent.has_target(), "a suspect, to be visited and confirmed actively");
}
