//! The episode's MCAP recording as the daemon writes it: opened with the episode, fed every
//! arm tick, perception frame, event, decision and fault, finished once the arms hold after
//! the end.

use bilbo_episode::Observation;
use bilbo_shm_types::BagMetricsMsg;

use crate::error::StartRefusal;

/// The episode's MCAP recording (bilbo-recording): everything both arms received and reported,
/// perception's frames and metrics, every event, decision, fault and plan, the config. Written
/// from this (non-real-time) thread, flushed at least every 100 ms so a killed daemon leaves a
/// readable file. A write error is logged once and ends the recording, never the episode.
pub(crate) struct Recording {
    recorder: Option<bilbo_recording::Recorder<std::io::BufWriter<std::fs::File>>>,
    pub(crate) path: std::path::PathBuf,
    pub(crate) episode_id: u64,
    /// When the outcome was written: from then on the file is finished as soon as both arms
    /// hold (see [`crate::episode_runner::EpisodeRunner::finish_recording`]).
    pub(crate) ended_ns: Option<u64>,
}

/// The longest a recording stays open after its outcome, waiting for the arms to hold.
pub(crate) const RECORD_AFTER_END_NS: u64 = 60_000_000_000;

impl Recording {
    pub(crate) fn write(
        &mut self,
        f: impl FnOnce(
            &mut bilbo_recording::Recorder<std::io::BufWriter<std::fs::File>>,
        ) -> Result<(), bilbo_recording::RecordError>,
    ) {
        if let Some(r) = &mut self.recorder
            && let Err(e) = f(r)
        {
            tracing::error!("recording {} stopped: {e}", self.path.display());
            self.recorder = None;
        }
    }

    /// One arm tick.
    pub(crate) fn tick(&mut self, arm: bilbo_shm_types::Arm, r: &crate::handoff::TickRecord) {
        if let Some(sp) = &r.setpoint {
            self.write(|rec| rec.setpoint_record(arm, sp));
        }
        if let Some(st) = &r.arm_state {
            self.write(|rec| rec.arm_state(arm, st));
        }
    }

    /// A fault.
    pub(crate) fn fault(&mut self, t_ns: u64, msg: &str) {
        let f = bilbo_recording::Fault {
            t_ns,
            episode_id: Some(self.episode_id),
            source: "bilbo-control".into(),
            code: "fault".into(),
            message: msg.to_owned(),
            action: "both arms stopped".into(),
        };
        self.write(|rec| rec.fault(&f));
    }

    /// Perception's output.
    pub(crate) fn metrics(&mut self, m: &BagMetricsMsg) {
        self.write(|rec| rec.bag_metrics(m));
    }

    /// A marker frame.
    pub(crate) fn markers(&mut self, f: &bilbo_shm_types::MarkerFrame) {
        self.write(|rec| rec.markers(f));
    }

    pub(crate) fn event(&mut self, e: &bilbo_shm_types::EpisodeEvent) {
        self.write(|rec| rec.episode_event(e));
    }

    pub(crate) fn flush_if_due(&mut self, now: u64) {
        self.write(|rec| rec.flush_if_due(now).map(|_| ()));
    }

    pub(crate) fn finish(mut self) -> Option<std::path::PathBuf> {
        let r = self.recorder.take()?;
        match r.finish() {
            Ok(_) => Some(self.path),
            Err(e) => {
                tracing::error!("recording {}: {e}", self.path.display());
                None
            }
        }
    }
}

/// `dir/<stem>.mcap`, or the first of `dir/<stem>-2.mcap`, `-3`, ... that does not exist yet:
/// a restarted daemon numbers its episodes from 1 again, and its recordings must not overwrite
/// those of the daemon before it (the recorder truncates) — least of all the one a killed
/// daemon left behind, which is all there is of that episode.
pub(crate) fn unused_path(dir: &std::path::Path, stem: &str) -> std::path::PathBuf {
    let first = dir.join(format!("{stem}.mcap"));
    if !first.exists() {
        return first;
    }
    (2u32..)
        .map(|n| dir.join(format!("{stem}-{n}.mcap")))
        .find(|p| !p.exists())
        .unwrap_or(first)
}

pub(crate) fn observation_record(o: &Observation) -> bilbo_recording::Observation {
    bilbo_recording::Observation {
        area_ratio: o.area_ratio,
        volume_ratio: o.volume_ratio,
        elongation: o.elongation,
        gripper_distance_m: Some(o.gripper_distance_m),
    }
}

impl Recording {
    /// Creates `path` (and its directory) for episode `info`, with the configuration.
    ///
    /// # Errors
    /// [`StartRefusal::Recording`]: no episode runs unrecorded.
    pub(crate) fn create(
        path: std::path::PathBuf,
        info: &bilbo_recording::EpisodeInfo,
        config: &bilbo_config::BilboConfig,
        now_ns: u64,
    ) -> Result<Recording, StartRefusal> {
        let refused = |reason: String| StartRefusal::Recording {
            path: path.display().to_string(),
            reason,
        };
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| refused(e.to_string()))?;
        }
        let recorder = bilbo_recording::Recorder::create(
            &path,
            info,
            config,
            bilbo_recording::RecorderOptions::default(),
            now_ns,
        )
        .map_err(|e| refused(e.to_string()))?;
        Ok(Recording {
            recorder: Some(recorder),
            path,
            episode_id: info.episode_id,
            ended_ns: None,
        })
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    #[test]
    fn a_taken_recording_name_gets_the_next_free_suffix() {
        struct Dir(std::path::PathBuf);
        impl Drop for Dir {
            fn drop(&mut self) {
                let _ = std::fs::remove_dir_all(&self.0);
            }
        }
        impl Dir {
            fn path(&self) -> &std::path::Path {
                &self.0
            }
        }
        let dir =
            Dir(std::env::temp_dir()
                .join(format!("bilbo-control-unused-path-{}", std::process::id())));
        std::fs::create_dir_all(dir.path()).unwrap();
        let first = super::unused_path(dir.path(), "episode-1-A-hard-bilbo-opt");
        assert_eq!(first, dir.path().join("episode-1-A-hard-bilbo-opt.mcap"));
        std::fs::write(&first, b"a killed daemon's recording").unwrap();
        let second = super::unused_path(dir.path(), "episode-1-A-hard-bilbo-opt");
        assert_eq!(second, dir.path().join("episode-1-A-hard-bilbo-opt-2.mcap"));
        std::fs::write(&second, b"").unwrap();
        assert_eq!(
            super::unused_path(dir.path(), "episode-1-A-hard-bilbo-opt"),
            dir.path().join("episode-1-A-hard-bilbo-opt-3.mcap")
        );
        assert_eq!(
            std::fs::read(&first).unwrap(),
            b"a killed daemon's recording"
        );
    }
}
