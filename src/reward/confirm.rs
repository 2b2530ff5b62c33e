//! Reward of an object confirmation (object_confirm), docs/rewards.md.

use super::answer::Confirmation;
use super::reading::Value;

/// What the pixel count says about the goal in view.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Presence {
    Present,
    Absent,
    /// Between the thresholds: too little to be sure either way.
    Uncertain,
}

/// Classify by the thresholds: present at or above `present_threshold` of
/// the view, absent at or below `absent_threshold`.
pub(crate) fn presence(c: &Confirmation) -> Presence {
    let pixels = c.pixel_count as f64;
    let view = c.image_pixels as f64;
    if pixels >= c.present_threshold * view {
        Presence::Present
    } else if pixels <= c.absent_threshold * view {
        Presence::Absent
    } else {
        Presence::Uncertain
    }
}

/// Right answer 1, wrong 0, Unconfirmed 0.5; when the truth is uncertain
/// every readable answer 0.5. Outdoor ("the object is outside the house")
/// is a way of saying the goal is not here, so it counts as False.
/// Unreadable answers, numbers and stair words score 0.
pub(crate) fn confirm_accuracy(c: &Confirmation, answer: Option<Value>) -> f64 {
    let says_present = match answer {
        Some(Value::Yes) => true,
        Some(Value::No | Value::Outdoor) => false,
        Some(Value::Unconfirmed) => return 0.5,
        Some(Value::Number { .. } | Value::Stair(_)) | None => return 0.0,
    };
    match presence(c) {
        Presence::Uncertain => 0.5,
        Presence::Present => f64::from(u8::from(says_present)),
        Presence::Absent => f64::from(u8::from(!says_present)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thresholds_are_inclusive() {
        // 1 % of 10_000 is 100 pixels, 0.05 % is 5.
        assert_eq!(presence(&Confirmation::new(100, 10_000)), Presence::Present);
        assert_eq!(presence(&Confirmation::new(99, 10_000)), Presence::Uncertain);
        assert_eq!(presence(&Confirmation::new(6, 10_000)), Presence::Uncertain);
        assert_eq!(presence(&Confirmation::new(5, 10_000)), Presence::Absent);
        assert_eq!(presence(&Confirmation::new(0, 10_000)), Presence::Absent);
    }

    #[test]
    fn answers() {
        let present = Confirmation::new(500, 10_000);
        let absent = Confirmation::new(0, 10_000);
        assert_eq!(confirm_accuracy(&present, Some(Value::Yes)), 1.0);
        assert_eq!(confirm_accuracy(&present, Some(Value::Outdoor)), 0.0);
        assert_eq!(confirm_accuracy(&absent, Some(Value::Outdoor)), 1.0);
        assert_eq!(confirm_accuracy(&absent, Some(Value::Unconfirmed)), 0.5);
        assert_eq!(confirm_accuracy(&absent, None), 0.0);
    }
}
