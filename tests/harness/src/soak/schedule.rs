//! What a soak runs: the episode kinds (scheme × fling method) it rotates through, and the
//! durations the bench command takes.
//!
//! A stack measures one bag in one initial state (the control refuses any other, because
//! perception's ratios are against that bag's demonstration), so a soak varies what the control
//! does with it: the three schemes of the paper and the three constrained DMPs. The simulated
//! bag itself differs from episode to episode, because bilbo-sim-mocap seeds a fresh bag from
//! its seed and the episode id at every episode start.

use std::time::Duration;

use bilbo_shm_types::{EpisodeCommand, EpisodeMode, InitialState, MethodCode, Name};

/// One kind of episode: the scheme and the fling's method (`Linear` for refinement-only
/// episodes, which never fling).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EpisodeKind {
    /// The scheme.
    pub mode: EpisodeMode,
    /// The fling's method.
    pub method: MethodCode,
}

/// Every scheme with every method once: 7 kinds (refinement-only has no fling method). The
/// order puts the short kinds first, so that a short run still sees several schemes.
pub const VARIED: [EpisodeKind; 7] = [
    EpisodeKind::new(EpisodeMode::DynamicOnly, MethodCode::Opt),
    EpisodeKind::new(EpisodeMode::RefinementOnly, MethodCode::Linear),
    EpisodeKind::new(EpisodeMode::Bilbo, MethodCode::Opt),
    EpisodeKind::new(EpisodeMode::DynamicOnly, MethodCode::Tau),
    EpisodeKind::new(EpisodeMode::Bilbo, MethodCode::Tc),
    EpisodeKind::new(EpisodeMode::DynamicOnly, MethodCode::Tc),
    EpisodeKind::new(EpisodeMode::Bilbo, MethodCode::Tau),
];

impl EpisodeKind {
    /// A kind.
    pub const fn new(mode: EpisodeMode, method: MethodCode) -> Self {
        EpisodeKind { mode, method }
    }

    /// The name the bench command takes and prints: `bilbo/opt`, `dynamic-only/tau`,
    /// `refine-only` (bilboctl's spelling).
    pub fn name(&self) -> String {
        let mode = match self.mode {
            EpisodeMode::Bilbo => "bilbo",
            EpisodeMode::DynamicOnly => "dynamic-only",
            EpisodeMode::RefinementOnly => return "refine-only".to_owned(),
        };
        format!("{mode}/{}", self.method.name())
    }

    /// Parses [`EpisodeKind::name`]'s spelling.
    pub fn parse(text: &str) -> Result<Self, String> {
        let (mode, method) = match text.split_once('/') {
            Some((m, k)) => (m, Some(k)),
            None => (text, None),
        };
        let bad = |why: &str| {
            format!(
                "episode kind {text:?}: {why} (expected bilbo/METHOD, dynamic-only/METHOD or \
                 refine-only, METHOD one of opt, tau, tc)"
            )
        };
        let mode = match mode {
            "bilbo" => EpisodeMode::Bilbo,
            "dynamic-only" => EpisodeMode::DynamicOnly,
            "refine-only" => EpisodeMode::RefinementOnly,
            other => return Err(bad(&format!("unknown scheme {other:?}"))),
        };
        let method = match (mode, method) {
            (EpisodeMode::RefinementOnly, None) => MethodCode::Linear,
            (EpisodeMode::RefinementOnly, Some(_)) => {
                return Err(bad(
                    "refine-only episodes never fling, so they take no method",
                ));
            }
            (_, None) => return Err(bad("the scheme flings, so it needs a method")),
            (_, Some("opt")) => MethodCode::Opt,
            (_, Some("tau")) => MethodCode::Tau,
            (_, Some("tc")) => MethodCode::Tc,
            (_, Some(other)) => return Err(bad(&format!("unknown method {other:?}"))),
        };
        Ok(EpisodeKind { mode, method })
    }

    /// The start command for this kind on `bag` in `state`.
    pub fn command(&self, request_id: u64, bag: Name, state: InitialState) -> EpisodeCommand {
        EpisodeCommand::start(request_id, bag, state, self.mode, self.method)
    }
}

/// A comma-separated list of kinds (`dynamic-only/opt,refine-only,bilbo/tc`), or `varied`
/// for [`VARIED`].
pub fn parse_schedule(text: &str) -> Result<Vec<EpisodeKind>, String> {
    if text == "varied" {
        return Ok(VARIED.to_vec());
    }
    let kinds = text
        .split(',')
        .map(|k| EpisodeKind::parse(k.trim()))
        .collect::<Result<Vec<_>, _>>()?;
    if kinds.is_empty() {
        return Err("the schedule is empty".to_owned());
    }
    Ok(kinds)
}

/// A duration such as `60s`, `30m`, `1h30m`, `1500ms` or a bare number of seconds.
pub fn parse_duration(text: &str) -> Result<Duration, String> {
    let bad = |why: &str| format!("duration {text:?}: {why} (expected e.g. 60s, 30m, 1h30m)");
    let t = text.trim();
    if t.is_empty() {
        return Err(bad("empty"));
    }
    if let Ok(secs) = t.parse::<u64>() {
        return Ok(Duration::from_secs(secs));
    }
    let mut total = Duration::ZERO;
    let mut rest = t;
    while !rest.is_empty() {
        let digits = rest
            .find(|c: char| !c.is_ascii_digit())
            .unwrap_or(rest.len());
        if digits == 0 {
            return Err(bad("a number must come before each unit"));
        }
        let n: u64 = rest[..digits]
            .parse()
            .map_err(|_| bad("the number is too large"))?;
        rest = &rest[digits..];
        let unit_len = rest
            .find(|c: char| c.is_ascii_digit())
            .unwrap_or(rest.len());
        let unit = match &rest[..unit_len] {
            "h" => Duration::from_secs(3600),
            "m" | "min" => Duration::from_secs(60),
            "s" => Duration::from_secs(1),
            "ms" => Duration::from_millis(1),
            "" => return Err(bad("a number needs a unit after another part")),
            other => return Err(bad(&format!("unknown unit {other:?}"))),
        };
        rest = &rest[unit_len..];
        let part = u32::try_from(n)
            .ok()
            .and_then(|n| unit.checked_mul(n))
            .ok_or_else(|| bad("too long"))?;
        total = total.checked_add(part).ok_or_else(|| bad("too long"))?;
    }
    if total.is_zero() {
        return Err(bad("must be longer than zero"));
    }
    Ok(total)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_in_the_bench_commands_spelling() {
        assert_eq!(parse_duration("60s"), Ok(Duration::from_secs(60)));
        assert_eq!(parse_duration("30m"), Ok(Duration::from_secs(1800)));
        assert_eq!(parse_duration("1h30m"), Ok(Duration::from_secs(5400)));
        assert_eq!(parse_duration("1500ms"), Ok(Duration::from_millis(1500)));
        assert_eq!(parse_duration("90"), Ok(Duration::from_secs(90)));
        for bad in ["", "m", "30x", "1h30", "0s", "99999999999999999999s", "-5s"] {
            let e = parse_duration(bad).expect_err(bad);
            assert!(e.contains(&format!("{bad:?}")), "{e}");
        }
    }

    #[test]
    fn kinds_round_trip_and_bad_ones_are_named() {
        for k in VARIED {
            assert_eq!(EpisodeKind::parse(&k.name()), Ok(k));
        }
        assert_eq!(parse_schedule("varied").unwrap().len(), VARIED.len());
        assert_eq!(
            parse_schedule("refine-only, bilbo/tc").unwrap(),
            vec![
                EpisodeKind::new(EpisodeMode::RefinementOnly, MethodCode::Linear),
                EpisodeKind::new(EpisodeMode::Bilbo, MethodCode::Tc)
            ]
        );
        for (bad, why) in [
            ("bilbo", "needs a method"),
            ("refine-only/opt", "take no method"),
            ("bilbo/none", "unknown method"),
            ("fling/opt", "unknown scheme"),
        ] {
            let e = parse_schedule(bad).expect_err(bad);
            assert!(e.contains(why), "{bad}: {e}");
        }
    }

    #[test]
    fn every_varied_kind_is_a_valid_start_command() {
        let bag = Name::new_name("A").unwrap();
        for k in VARIED {
            k.command(1, bag, InitialState::Hard)
                .validate()
                .unwrap_or_else(|e| panic!("{}: {e}", k.name()));
        }
    }
}
