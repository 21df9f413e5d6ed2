//! The radio channel between each vehicle and its follower (formulation section 5).
//!
//! Packets are sent on ticks t with t mod P = 0 and delivered at the start of
//! t + 1 + delay (+ jitter), or dropped. The fate of the packet sent at tick t to
//! receiver r depends on (seed, t, r) (and, for a Gilbert-Elliott channel, on the
//! receiver's chain, itself a function of its earlier draws) alone through SplitMix64, so
//! every implementation drops the same packets, and adding a vehicle reshuffles nothing
//! for the others.

/// SplitMix64 (Steele, Lea and Flood; the generator of Java's `SplittableRandom`): a
/// tiny, well-known generator, so every draw is the same on every machine. The one
/// implementation of the project: the channel's loss draws, the seeded corpus and the
/// tests' generators all take their bits from it.
///
/// The state is public so that a stream can be started from any seed, `SplitMix64(seed)`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// The stream seeded with `seed`.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A double uniform in [0, 1): the top 53 bits of the next output, times 2^-53.
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * 2f64.powi(-53)
    }

    /// A double uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// An integer uniform in [0, n) (n > 0; the plain remainder, so slightly biased
    /// for an `n` that does not divide 2^64).
    pub fn below(&mut self, n: u64) -> u64 {
        self.next_u64() % n
    }
}

/// The independent random streams of a run, each a use of [`draw`]. The number of a
/// stream goes into the top byte of the draw's seed; no draw depends on the number of
/// vehicles, threads or processes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Stream {
    /// Whether a packet is dropped (the paper's loss draw).
    Loss = 0,
    /// The transitions of a receiver's Gilbert-Elliott chain.
    ChannelState = 1,
    /// The first uniform of a radar-noise Box-Muller pair.
    RadarFirst = 2,
    /// The second uniform of a radar-noise Box-Muller pair.
    RadarSecond = 3,
    /// A delivery's delay jitter.
    DelayJitter = 4,
}

/// The draw U_k(seed, t, r) in [0, 1) of stream `k` for vehicle (receiver) `r` at tick
/// `t`: the first [`SplitMix64::unit`] of the stream seeded with
/// `seed ^ (t * 65536 + r) ^ (k << 56)` (wrapping). Every random number of a run is one.
pub fn draw(seed: u64, tick: u64, receiver: u64, stream: Stream) -> f64 {
    let x = seed ^ tick.wrapping_mul(65536).wrapping_add(receiver) ^ ((stream as u64) << 56);
    SplitMix64(x).unit()
}

/// The loss draw U(seed, t, r) = U_0(seed, t, r) ([`draw`] of [`Stream::Loss`]).
pub fn loss_draw(seed: u64, tick: u64, receiver: u64) -> f64 {
    draw(seed, tick, receiver, Stream::Loss)
}

/// How the channel drops scheduled deliveries.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LossModel {
    /// Each independently with probability `loss` in [0, 1).
    Bernoulli {
        /// The drop probability.
        loss: f64,
    },
    /// A two-state chain per receiver, advanced on every scheduled send: first the
    /// transition (stream 1), then the drop (stream 0) with the new state's loss.
    GilbertElliott {
        /// Probability of going from good to bad.
        p_good_to_bad: f64,
        /// Probability of going from bad to good.
        p_bad_to_good: f64,
        /// Drop probability in the good state.
        loss_good: f64,
        /// Drop probability in the bad state.
        loss_bad: f64,
    },
}

/// The state of one receiver's Gilbert-Elliott chain (good before the first send).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ChainState {
    /// In the bad state.
    pub bad: bool,
}

/// What the channel decided for one scheduled delivery, at its send tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Fate {
    /// Dropped by the channel.
    pub dropped: bool,
    /// The tick at whose start it is due (delivered, or known lost).
    pub due: u64,
}

/// Rate, loss and delay of the channel (formulation section 5, scenario models section 2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Channel {
    /// Communication period P (ticks, >= 1).
    pub period_ticks: u64,
    /// How deliveries are dropped.
    pub model: LossModel,
    /// Extra ticks between a send and its delivery.
    pub delay_ticks: u64,
    /// A further uniform 0..=J ticks per delivery.
    pub jitter_ticks: u64,
    /// Seed of every draw.
    pub seed: u64,
}

impl Channel {
    /// The channel of scenario `config`, its draws seeded with `seed`.
    pub fn from_config(config: &crate::config::ScenarioConfig, seed: u64) -> Self {
        let c = &config.channel;
        let model = match c.model {
            crate::config::ChannelModel::Bernoulli => LossModel::Bernoulli { loss: config.loss },
            crate::config::ChannelModel::GilbertElliott => LossModel::GilbertElliott {
                p_good_to_bad: c.p_good_to_bad,
                p_bad_to_good: c.p_bad_to_good,
                loss_good: c.loss_good,
                loss_bad: c.loss_bad,
            },
        };
        Self {
            period_ticks: config.comm_period_ticks(),
            model,
            delay_ticks: c.delay_ticks,
            jitter_ticks: c.delay_jitter_ticks,
            seed,
        }
    }

    /// A Bernoulli channel without delay (the paper's).
    pub fn bernoulli(period_ticks: u64, loss: f64, seed: u64) -> Self {
        Self {
            period_ticks,
            model: LossModel::Bernoulli { loss },
            delay_ticks: 0,
            jitter_ticks: 0,
            seed,
        }
    }

    /// Whether a packet sent at `tick` is transmitted.
    pub fn scheduled(&self, tick: u64) -> bool {
        tick.is_multiple_of(self.period_ticks.max(1))
    }

    /// The fate of the delivery to `receiver` of the packet sent at the scheduled tick
    /// `tick_sent`, advancing the receiver's `chain` (call once per scheduled send and
    /// receiver, in tick order, whether or not the sender transmitted).
    pub fn decide(&self, tick_sent: u64, receiver: u32, chain: &mut ChainState) -> Fate {
        let r = u64::from(receiver);
        let dropped = match self.model {
            LossModel::Bernoulli { loss } => loss_draw(self.seed, tick_sent, r) < loss,
            LossModel::GilbertElliott {
                p_good_to_bad,
                p_bad_to_good,
                loss_good,
                loss_bad,
            } => {
                let u = draw(self.seed, tick_sent, r, Stream::ChannelState);
                chain.bad = if chain.bad {
                    u >= p_bad_to_good
                } else {
                    u < p_good_to_bad
                };
                let loss = if chain.bad { loss_bad } else { loss_good };
                loss_draw(self.seed, tick_sent, r) < loss
            }
        };
        let jitter = if self.jitter_ticks == 0 {
            0
        } else {
            let u = draw(self.seed, tick_sent, r, Stream::DelayJitter);
            // u < 1, so the product is below J + 1; the cast truncates (floor).
            ((u * (self.jitter_ticks + 1) as f64) as u64).min(self.jitter_ticks)
        };
        Fate {
            dropped,
            due: tick_sent + 1 + self.delay_ticks + jitter,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loss_draws_reproduce_the_spec_vectors() {
        let cases = [
            ((1, 0, 1), 0.8833108082136426),
            ((1, 0, 2), 0.11345034205715454),
            ((1, 10, 1), 0.5287480228726711),
            ((7, 120, 4), 0.8622453480059361),
            ((12345678901, 0, 1), 0.6333657523317067),
        ];
        for ((seed, t, r), want) in cases {
            assert_eq!(loss_draw(seed, t, r), want, "U({seed}, {t}, {r})");
        }
        let channel = Channel::bernoulli(10, 0.25, 1);
        let mut chain = ChainState::default();
        assert!(!channel.decide(0, 1, &mut chain).dropped);
        assert!(
            channel.decide(0, 2, &mut chain).dropped,
            "the spec's dropped example"
        );
    }

    #[test]
    fn every_stream_reproduces_the_spec_vectors() {
        let cases = [
            (Stream::ChannelState, 0.7887817109164945),
            (Stream::RadarFirst, 0.9139871959378112),
            (Stream::RadarSecond, 0.06086841402204057),
            (Stream::DelayJitter, 0.7421862232617445),
        ];
        for (stream, want) in cases {
            assert_eq!(draw(1, 0, 1, stream), want, "{stream:?}");
        }
        // Stream 0 is the loss draw, unchanged.
        for (seed, t, r) in [(1, 0, 1), (7, 120, 4), (12345678901, 3, 9)] {
            assert_eq!(draw(seed, t, r, Stream::Loss), loss_draw(seed, t, r));
        }
        // The streams are independent in the sense that matters here: no two give the
        // same draw at the same (seed, t, r).
        let all = [
            Stream::Loss,
            Stream::ChannelState,
            Stream::RadarFirst,
            Stream::RadarSecond,
            Stream::DelayJitter,
        ];
        for t in 0..50 {
            let draws: Vec<u64> = all.iter().map(|&k| draw(3, t, 2, k).to_bits()).collect();
            let distinct: std::collections::BTreeSet<_> = draws.iter().collect();
            assert_eq!(distinct.len(), all.len(), "tick {t}");
        }
    }

    #[test]
    fn splitmix64_reproduces_its_reference_stream() {
        // The published outputs of SplitMix64 seeded with 1234567.
        let mut rng = SplitMix64::new(1234567);
        let want = [
            6457827717110365317,
            3203168211198807973,
            9817491932198370423,
            4593380528125082431,
            16408922859458223821,
        ];
        for w in want {
            assert_eq!(rng.next_u64(), w);
        }
    }

    #[test]
    fn schedule_follows_the_period() {
        let channel = Channel::bernoulli(10, 0.0, 0);
        let sent: Vec<u64> = (0..35).filter(|&t| channel.scheduled(t)).collect();
        assert_eq!(sent, vec![0, 10, 20, 30]);
        let every = Channel {
            period_ticks: 1,
            ..channel
        };
        assert!((0..20).all(|t| every.scheduled(t)));
    }

    #[test]
    fn the_loss_rate_is_close_to_p_and_other_seeds_drop_other_packets() {
        let a = Channel::bernoulli(1, 0.25, 1);
        let b = Channel { seed: 2, ..a };
        let draws = 40_000u64;
        let dropped = |c: &Channel, t: u64| c.decide(t, 3, &mut ChainState::default()).dropped;
        let lost = (0..draws).filter(|&t| dropped(&a, t)).count() as f64;
        assert!(
            (lost / draws as f64 - 0.25).abs() < 0.01,
            "{}",
            lost / draws as f64
        );
        let differ = (0..1000)
            .filter(|&t| dropped(&a, t) != dropped(&b, t))
            .count();
        assert!(
            differ > 200,
            "seeds 1 and 2 should give different patterns ({differ})"
        );
    }
}
