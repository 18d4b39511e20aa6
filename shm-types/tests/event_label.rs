//! The one wording of an event's context for people (bilboctl watch, the live view).

use bilbo_shm_types::{EpisodeEvent, EpisodeStage};

fn event(actions: u32) -> EpisodeEvent {
    EpisodeEvent {
        episode_id: 4,
        stage: EpisodeStage::Refinement.code(),
        action_index: actions,
        ..EpisodeEvent::default()
    }
}

#[test]
fn the_context_label_counts_actions_in_the_right_number() {
    assert_eq!(event(0).context_label(), "[ep 4 · refinement · 0 actions]");
    assert_eq!(event(1).context_label(), "[ep 4 · refinement · 1 action]");
    assert_eq!(event(2).context_label(), "[ep 4 · refinement · 2 actions]");
}
