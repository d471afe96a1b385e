//! Prometheus metrics shared by the sessions and the HTTP layer.
//!
//! One [`Metrics`] per process; `/metrics` encodes its registry as Prometheus text.

use prometheus_client::encoding::EncodeLabelSet;
use prometheus_client::metrics::counter::Counter;
use prometheus_client::metrics::family::Family;
use prometheus_client::metrics::gauge::Gauge;
use prometheus_client::metrics::histogram::Histogram;
use prometheus_client::registry::Registry;

/// Labels of per-robot metrics.
#[derive(Debug, Clone, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct RobotLabel {
    /// Robot id.
    pub robot: String,
}

/// Labels of the move counter.
#[derive(Debug, Clone, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct OutcomeLabel {
    /// Robot id.
    pub robot: String,
    /// `succeeded`, `failed`, `stopped`, `preempted`.
    pub outcome: String,
}

/// Labels of the HTTP request metrics.
#[derive(Debug, Clone, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct RequestLabel {
    /// HTTP method.
    pub method: String,
    /// The matched route template (`/v1/robots/{id}/moves`), not the raw path.
    pub route: String,
    /// Response status code.
    pub status: u16,
}

/// Labels of the HTTP latency histogram.
#[derive(Debug, Clone, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct RouteLabel {
    /// HTTP method.
    pub method: String,
    /// The matched route template.
    pub route: String,
}

fn loop_period_histogram() -> Histogram {
    // 0.5 ms … 65 ms, factor 1.25: resolves both 2 ms (e-Series) and 8 ms (CB3) cycles.
    Histogram::new(prometheus_client::metrics::histogram::exponential_buckets(0.0005, 1.25, 23))
}

fn jitter_histogram() -> Histogram {
    // 1 µs … 16 ms, factor 2.
    Histogram::new(prometheus_client::metrics::histogram::exponential_buckets(1e-6, 2.0, 15))
}

fn latency_histogram() -> Histogram {
    Histogram::new(prometheus_client::metrics::histogram::exponential_buckets(0.0001, 2.0, 16))
}

/// Every metric urmotion exports.
#[derive(Debug)]
pub struct Metrics {
    registry: Registry,
    /// Measured control-loop period per robot (s).
    pub loop_period: Family<RobotLabel, Histogram, fn() -> Histogram>,
    /// `|measured period − nominal period|` per robot (s).
    pub loop_jitter: Family<RobotLabel, Histogram, fn() -> Histogram>,
    /// Ticks that started more than one period late.
    pub deadline_misses: Family<RobotLabel, Counter>,
    /// Ended moves by outcome.
    pub moves: Family<OutcomeLabel, Counter>,
    /// Open state streams (SSE, WebSocket, gRPC StreamState, gRPC move feedback) per robot.
    pub subscribers: Family<RobotLabel, Gauge>,
    /// HTTP requests by route and status.
    pub http_requests: Family<RequestLabel, Counter>,
    /// HTTP request latency by route (s).
    pub http_latency: Family<RouteLabel, Histogram, fn() -> Histogram>,
}

impl Default for Metrics {
    fn default() -> Self {
        Self::new()
    }
}

impl Metrics {
    /// A fresh registry with every metric registered.
    pub fn new() -> Self {
        let mut registry = Registry::with_prefix("urmotion");
        let loop_period = Family::<RobotLabel, Histogram, fn() -> Histogram>::new_with_constructor(
            loop_period_histogram as fn() -> Histogram,
        );
        let loop_jitter = Family::<RobotLabel, Histogram, fn() -> Histogram>::new_with_constructor(
            jitter_histogram as fn() -> Histogram,
        );
        let deadline_misses = Family::<RobotLabel, Counter>::default();
        let moves = Family::<OutcomeLabel, Counter>::default();
        let subscribers = Family::<RobotLabel, Gauge>::default();
        let http_requests = Family::<RequestLabel, Counter>::default();
        let http_latency = Family::<RouteLabel, Histogram, fn() -> Histogram>::new_with_constructor(
            latency_histogram as fn() -> Histogram,
        );
        registry.register_with_unit(
            "loop_period",
            "Measured control-loop period",
            prometheus_client::registry::Unit::Seconds,
            loop_period.clone(),
        );
        registry.register_with_unit(
            "loop_jitter",
            "Deviation of the measured control-loop period from the nominal one",
            prometheus_client::registry::Unit::Seconds,
            loop_jitter.clone(),
        );
        registry.register(
            "loop_deadline_misses",
            "Control ticks that started more than one period late",
            deadline_misses.clone(),
        );
        registry.register("moves", "Moves ended, by outcome", moves.clone());
        registry.register(
            "subscribers",
            "Open state streams (SSE, WebSocket, gRPC StreamState and the feedback of gRPC moves)",
            subscribers.clone(),
        );
        registry.register("http_requests", "HTTP requests, by route and status", http_requests.clone());
        registry.register_with_unit(
            "http_request_duration",
            "HTTP request latency",
            prometheus_client::registry::Unit::Seconds,
            http_latency.clone(),
        );
        Self {
            registry,
            loop_period,
            loop_jitter,
            deadline_misses,
            moves,
            subscribers,
            http_requests,
            http_latency,
        }
    }

    /// The Prometheus text exposition of every metric.
    pub fn encode(&self) -> String {
        let mut text = String::new();
        // Writing into a String cannot fail.
        let _ = prometheus_client::encoding::text::encode(&mut text, &self.registry);
        text
    }
}
