use thiserror::Error;

/// Everything that can be wrong with input handed to the core library.
///
/// Each variant names what was wrong and where, so a caller can show it to a user as is.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CoreError {
    /// A belief has no factors, or a factor has no values.
    #[error("{what}: {detail}")]
    Shape {
        /// Which input (e.g. `start_belief`).
        what: String,
        /// What is wrong with its shape.
        detail: String,
    },
    /// A probability or weight that is negative, NaN or infinite.
    #[error(
        "{what}: factor {factor}, value {value} is {}, allowed: a finite number {allowed}",
        crate::score::compact(*.found)
    )]
    BadNumber {
        /// Which input.
        what: String,
        /// Factor index.
        factor: usize,
        /// Value index within the factor.
        value: usize,
        /// The offending number.
        found: f64,
        /// The allowed range, in words.
        allowed: &'static str,
    },
    /// A factor whose probabilities do not sum to one.
    #[error("{what}: factor {factor} sums to {sum}, allowed: 1 within {tolerance}")]
    NotNormalized {
        /// Which input.
        what: String,
        /// Factor index.
        factor: usize,
        /// The sum found.
        sum: f64,
        /// The tolerance allowed.
        tolerance: f64,
    },
    /// An information that refers to a factor or value that does not exist.
    #[error("{what}: {detail}")]
    BadInformation {
        /// Which input.
        what: String,
        /// What is wrong.
        detail: String,
    },
    /// A parameter outside its allowed range.
    #[error("{name} = {found} is out of range, allowed: {allowed}")]
    OutOfRange {
        /// Parameter name.
        name: String,
        /// The value found, as text.
        found: String,
        /// The allowed range.
        allowed: String,
    },
    /// The exact planner would exceed its node limit.
    #[error(
        "exact search exceeded max_nodes = {limit} at timestep {t}; use mode = \"pruned\", or a larger max_nodes where the memory bound allows one"
    )]
    NodeLimit {
        /// The limit.
        limit: usize,
        /// The layer where it was exceeded.
        t: usize,
    },
    /// A layer whose candidate edges would take more memory than
    /// [`MAX_LAYER_CANDIDATES`](crate::planner::MAX_LAYER_CANDIDATES) allows.
    #[error(
        "timestep {t}: {nodes} nodes × {edges} candidate edges each is {}, allowed: at most {allowed} a layer (memory); use a smaller beam_width or max_nodes, or fewer informations",
        .nodes.saturating_mul(*.edges)
    )]
    LayerTooLarge {
        /// The layer being expanded.
        t: usize,
        /// Its nodes.
        nodes: usize,
        /// Candidate edges a node (informations + null).
        edges: usize,
        /// The bound on nodes × edges.
        allowed: usize,
    },
    /// A layer whose nodes' beliefs would take more memory than
    /// [`MAX_LAYER_BELIEF_VALUES`](crate::planner::MAX_LAYER_BELIEF_VALUES) allows.
    #[error(
        "timestep {t}: {nodes} nodes × beliefs of {width} values is {}, allowed: at most {allowed} values a layer (memory); use a smaller beam_width or max_nodes",
        .nodes.saturating_mul(*.width)
    )]
    LayerBeliefsTooLarge {
        /// The layer.
        t: usize,
        /// Its nodes.
        nodes: usize,
        /// Values of one belief.
        width: usize,
        /// The bound on nodes × width.
        allowed: usize,
    },
    /// A domain reported an error (invalid action, ...).
    #[error("domain: {0}")]
    Domain(String),
}

/// Shorthand for results with [`CoreError`].
pub type Result<T, E = CoreError> = std::result::Result<T, E>;
