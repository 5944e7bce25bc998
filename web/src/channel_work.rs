//! The engine's per-channel work (issue 29, part 2): each marker's
//! segment-cost table, built a marker at a time between the engine's
//! slices and kept for the next request of the same recovery and bound
//! (a new rate then splits at once), and the split of the budget.

use mokey_core::Motion;
use mokey_core::channels::{ChannelKeys, ChannelTables, TablesBuilder, segment_bound};
use mokey_core::recover::Recovery;

/// The most the tables may take in the app (bytes): a tab's memory.
const MAX_TABLE_BYTES: u64 = 1 << 30;

/// What a request for per-channel keys asks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ChannelAsk {
    pub(crate) recovery: Recovery,
    /// Keys per marker, on average.
    pub(crate) count: usize,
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
    building: Option<TablesBuilder>,
}

impl ChannelWork {
    /// Advances `ask` on `motion` until `over` says stop.
    pub(crate) fn advance(
        &mut self,
        motion: &Motion,
        ask: ChannelAsk,
        over: &dyn Fn() -> bool,
    ) -> Advance {
        let frames = motion.frame_count();
        if frames < 2 {
            return Advance::Failed("per-channel keys need two frames at least".to_owned());
        }
        let bound = segment_bound(frames, ask.count).clamp(1, frames - 1);
        let want = (bound, ask.recovery == Recovery::Cubic);
        let bytes = 8 * frames as u64 * bound as u64 * motion.marker_count() as u64;
        if bytes > MAX_TABLE_BYTES {
            return Advance::Failed(format!(
                "per-channel keys at {} keys a marker need {:.1} GB of tables here: ask for fewer keys, or use `mokey extract --per-channel`",
                ask.count,
                bytes as f64 / 1e9
            ));
        }
        if self.built.as_ref().map(ChannelTables::built_for) != Some(want) {
            if self.building.as_ref().map(TablesBuilder::built_for) != Some(want) {
                self.building = Some(ChannelTables::builder(motion, ask.recovery, bound));
            }
            let Some(builder) = self.building.as_mut() else {
                return Advance::Working;
            };
            while !builder.step(motion) {
                if over() {
                    return Advance::Working;
                }
            }
            self.built = self.building.take().map(TablesBuilder::finish);
        }
        match &self.built {
            Some(tables) => Advance::Done(tables.split(ask.count * tables.channel_count())),
            None => Advance::Working,
        }
    }

    /// The share of the table being built, if one is.
    pub(crate) fn progress(&self, motion: &Motion) -> Option<f64> {
        self.building.as_ref().map(|b| b.progress(motion))
    }
}
