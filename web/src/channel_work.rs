//! The engine's per-channel work (issue 29, part 2): each channel's
//! segment-cost table (a marker's position, or on a skeleton a joint's
//! rotation and the root's path), built a channel at a time between the
//! engine's slices and kept for the next request of the same recovery and
//! bound (a new rate then splits at once), and the split of the budget
//! (with shared key times where they pay, if asked).

use mokey_core::Motion;
use mokey_core::channels::{
    ChannelKeys, ChannelTables, JointTablesBuilder, TablesBuilder, segment_bound,
};
use mokey_core::pose::Poses;
use mokey_core::recover::Recovery;

/// The most the tables may take in the app (bytes): a tab's memory.
const MAX_TABLE_BYTES: u64 = 1 << 30;

/// What a request for per-channel keys asks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ChannelAsk {
    pub(crate) recovery: Recovery,
    /// Keys per channel, on average.
    pub(crate) count: usize,
    /// Channels that move together share their key times where it pays.
    pub(crate) share: bool,
}

/// A table under way: the markers', or a skeleton's channels'.
#[derive(Debug)]
enum Building {
    Markers(TablesBuilder),
    Joints(JointTablesBuilder),
}

impl Building {
    fn built_for(&self) -> (usize, bool) {
        match self {
            Self::Markers(b) => b.built_for(),
            Self::Joints(b) => b.built_for(),
        }
    }
}

/// Where the work stands after a step.
pub(crate) enum Advance {
    Working,
    Done(ChannelKeys),
    Failed(String),
}

/// The tables built, and the one being built.
#[derive(Debug, Default)]
pub(crate) struct ChannelWork {
    built: Option<ChannelTables>,
    building: Option<Building>,
}

impl ChannelWork {
    /// Advances `ask` on the take (`motion`, and `poses`: a skeleton's
    /// channels are its joints' rotations and the root's path) until
    /// `over` says stop.
    pub(crate) fn advance(
        &mut self,
        (motion, poses): (&Motion, &Poses),
        ask: ChannelAsk,
        over: &dyn Fn() -> bool,
    ) -> Advance {
        let frames = poses.frame_count();
        if frames < 2 {
            return Advance::Failed("per-channel keys need two frames at least".to_owned());
        }
        let joints = poses.rig().local;
        let channels = if joints {
            poses.node_count() + 1
        } else {
            motion.marker_count()
        };
        let bound = segment_bound(frames, ask.count).clamp(1, frames - 1);
        let want = (bound, ask.recovery == Recovery::Cubic);
        let bytes = 8 * frames as u64 * bound as u64 * channels as u64;
        if bytes > MAX_TABLE_BYTES {
            return Advance::Failed(format!(
                "per-channel keys at {} keys a channel need {:.1} GB of tables here: ask for fewer keys, or use `mokey extract --per-channel`",
                ask.count,
                bytes as f64 / 1e9
            ));
        }
        if self.built.as_ref().map(ChannelTables::built_for) != Some(want) {
            if self.building.as_ref().map(Building::built_for) != Some(want) {
                self.building = Some(if joints {
                    match JointTablesBuilder::new(poses, bound, ask.recovery) {
                        Ok(b) => Building::Joints(b),
                        Err(e) => return Advance::Failed(e.to_string()),
                    }
                } else {
                    Building::Markers(ChannelTables::builder(motion, ask.recovery, bound))
                });
            }
            let done = match self.building.as_mut() {
                None => return Advance::Working,
                Some(Building::Markers(b)) => loop {
                    if b.step(motion) {
                        break true;
                    }
                    if over() {
                        break false;
                    }
                },
                Some(Building::Joints(b)) => loop {
                    if b.step(poses) {
                        break true;
                    }
                    if over() {
                        break false;
                    }
                },
            };
            if !done {
                return Advance::Working;
            }
            self.built = self.building.take().map(|b| match b {
                Building::Markers(b) => b.finish(),
                Building::Joints(b) => b.finish(poses),
            });
        }
        match &self.built {
            Some(tables) => {
                let budget = ask.count * tables.channel_count();
                Advance::Done(if ask.share {
                    tables
                        .shared_for(budget, (motion, poses), ask.recovery)
                        .keys
                } else {
                    tables.split(budget)
                })
            }
            None => Advance::Working,
        }
    }

    /// The share of the table being built, if one is.
    pub(crate) fn progress(&self, motion: &Motion) -> Option<f64> {
        self.building.as_ref().map(|b| match b {
            Building::Markers(b) => b.progress(motion),
            Building::Joints(b) => b.progress(),
        })
    }
}
