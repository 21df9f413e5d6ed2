//! # What a run's records say: the run summary and the report's metrics
//!
//! Both are computed from [`TickRecord`](crate::runlog::TickRecord)s only, by pure code,
//! so `platoon sim`, `platoon run` and `platoon report` agree wherever the runs did. The
//! rules they share exist once: collision episodes ([`episodes`]), the per-vehicle run
//! metrics ([`follower`]) and the percentile rule ([`percentiles`]).

pub mod episodes;
pub mod follower;
pub mod percentiles;
pub mod report;
pub mod summary;
pub mod text_table;

pub use episodes::{collisions_of, Collision, EpisodeTracker};
pub use follower::{FollowerStats, FollowerTracker};
pub use percentiles::{nearest_rank, Percentiles};
pub use report::{
    mbc_packet_bytes, sampling_time, ChannelMetrics, FollowerMetrics, Metrics, StringStability,
    VehicleMetrics,
};
pub use summary::{ChannelSummary, RunIdentity, RunParams, Summary, SummaryBuilder};
