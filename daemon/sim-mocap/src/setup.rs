//! Which bag the source simulates, and how each episode's bag is seeded.

use bilbo_surrogate::{InitialState, SurrogateBag, SurrogateParams, default_params};

use crate::error::SimMocapError;

/// The bag the source simulates: its surrogate parameters (by name), its initial state and the
/// seed of the first bag. Fixed for the process's lifetime; each episode gets a fresh bag of
/// the same kind ([`BagSetup::bag_for_episode`]).
#[derive(Debug, Clone, PartialEq)]
pub struct BagSetup {
    params: SurrogateParams,
    initial: InitialState,
    seed: u64,
}

impl BagSetup {
    /// The paper's bag `bag` ("A".."E", case-insensitive) in `initial` state, seeded `seed`.
    /// Errors name the bag when the surrogate has no parameters for it, or the field when its
    /// parameters do not validate.
    pub fn new(bag: &str, initial: InitialState, seed: u64) -> Result<Self, SimMocapError> {
        let params = default_params(bag).ok_or_else(|| SimMocapError::UnknownBag {
            bag: bag.to_owned(),
        })?;
        Self::with_params(params, initial, seed)
    }

    /// A setup with explicit surrogate parameters (checked here, so every later bag can be
    /// built without an error path).
    pub fn with_params(
        params: SurrogateParams,
        initial: InitialState,
        seed: u64,
    ) -> Result<Self, SimMocapError> {
        params.validate()?;
        Ok(BagSetup {
            params,
            initial,
            seed,
        })
    }

    /// The surrogate parameters.
    pub fn params(&self) -> &SurrogateParams {
        &self.params
    }

    /// The bag's name ("A".."E").
    pub fn bag_name(&self) -> &str {
        &self.params.bag
    }

    /// The initial state every bag starts in.
    pub fn initial(&self) -> InitialState {
        self.initial
    }

    /// The seed of the bag before any episode (`--seed`).
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The seed of episode `episode_id`'s bag: `seed + episode_id` (wrapping), so episode N's
    /// bag is the same whenever and however often the stack is run with the same `--seed`, and
    /// the bag before any episode (id 0) is seeded `seed` itself.
    pub fn seed_for_episode(&self, episode_id: u64) -> u64 {
        self.seed.wrapping_add(episode_id)
    }

    /// A fresh bag for episode `episode_id` (0: before any episode). The parameters were
    /// validated by the constructor, so this does not fail in practice; the error is passed on
    /// rather than assumed away.
    pub fn bag_for_episode(&self, episode_id: u64) -> Result<SurrogateBag, SimMocapError> {
        Ok(SurrogateBag::new(
            &self.params,
            self.initial,
            self.seed_for_episode(episode_id),
        )?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_bags_are_known_case_insensitively_and_others_are_a_clear_error() {
        for bag in ["A", "b", "C", "d", "E"] {
            let s = BagSetup::new(bag, InitialState::Hard, 7).unwrap();
            assert_eq!(s.bag_name(), bag.to_ascii_uppercase());
        }
        let e = BagSetup::new("Z", InitialState::Easy, 7).unwrap_err();
        assert_eq!(e, SimMocapError::UnknownBag { bag: "Z".into() });
        assert!(e.to_string().contains("\"Z\""), "{e}");
    }

    #[test]
    fn bad_parameters_are_rejected_with_the_field() {
        let mut p = default_params("A").unwrap();
        p.width_m = -1.0;
        let e = BagSetup::with_params(p, InitialState::Hard, 1).unwrap_err();
        assert!(matches!(e, SimMocapError::Surrogate(_)), "{e:?}");
        assert!(e.to_string().contains("width_m"), "{e}");
    }

    #[test]
    fn each_episode_has_its_own_seed_and_the_same_episode_the_same_bag() {
        let s = BagSetup::new("A", InitialState::Hard, 7).unwrap();
        assert_eq!(s.seed_for_episode(0), 7);
        assert_eq!(s.seed_for_episode(3), 10);
        assert_eq!(
            BagSetup::new("A", InitialState::Hard, u64::MAX)
                .unwrap()
                .seed_for_episode(2),
            1
        );
        let a = s.bag_for_episode(3).unwrap().state();
        let b = s.bag_for_episode(3).unwrap().state();
        let c = s.bag_for_episode(4).unwrap().state();
        assert_eq!(a, b);
        assert_ne!(a.crumple, c.crumple);
        // A hard bag: crumpled, shut.
        assert!(a.crumple > 0.8 && a.openness < 0.06, "{a:?}");
    }
}
