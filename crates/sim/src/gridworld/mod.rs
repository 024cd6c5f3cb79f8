//! Domain 1 (§6.1): search and recover on an N×N grid.
//!
//! # The world
//! M objects, each of a uniformly random type among K (`T1..TK`), sit at M distinct uniformly
//! random cells; the agent starts at [`GridConfig::start`]. Actions and rewards are exactly
//! §6.1's: [`GridAction::Move`] one cell (−1; moving off the grid is an invalid action and
//! [`Domain::execute`] returns [`CoreError::Domain`]); [`GridAction::Detect`] whether an object
//! of a type is at the agent's cell (−5), with the configured false-positive and
//! false-negative rates drawn from their own seeded RNG stream; [`GridAction::Recover`] an
//! object of a type at the agent's cell (−20 and the object is removed if one is there, else
//! −100). The episode is done when all M objects are recovered.
//!
//! # The agent's belief and the human-facing factors
//! Per cell a distribution over `T1..TK, empty`, uniform at the start (§6.1), updated by a
//! Bayes filter ([`GridBelief`]): Detect readings with the noise likelihoods (with zero rates a
//! negative rules the type out and a positive makes it certain), a successful Recover makes the
//! cell empty, a failed Recover(t) rules t out. The agent knows M, so after its M-th recovery
//! every other cell is certainly empty. The human-facing factors are the same cells, named
//! `(x, y)` with values `T1..TK, empty`, in lexicographic `(x, y)` order (cell index
//! `x·N + y`); [`Domain::human_facing`] is the belief itself. The information space is
//! `At(t, l)` and `NotAt(t, l)` for every type t and cell l (not for `empty`), so
//! |I| = 2·K·N² plus the implicit null; texts read `At(T1, (2, 3))`, `NotAt(T3, (0, 0))`.
//!
//! With `empty_value = false` (the Figure 2 scenario) a cell's values are `T1..TK` only and
//! every cell holds an object; a cell where the agent recovered its object keeps the recovered
//! type as certain (the factor says what was there), and observations there change nothing.
//!
//! # The acting plan
//! [`Domain::plan_actions`] plans under the maximum-likelihood determinization: every
//! observation is predicted to be its more likely outcome ([`Domain::predict`]), and
//! [`Domain::violates`] is `predicted != actual`, which triggers a replan.
//!
//! * **Which cells.** A cell needs a visit unless the agent recovered its object or the belief
//!   resolves it on `empty` (one value with probability ≥ 1 − 1e-9). Nothing is planned once M
//!   objects are recovered.
//! * **Sweep.** Cells are visited in a boustrophedon (snake) order, moving between consecutive
//!   cells by a shortest path (x first, then y). Candidates are the snakes along rows or
//!   columns from each of the four corners, each either started at the agent's cell (forward,
//!   then the part before it backwards; or backwards, then the rest forward) or from its
//!   corner: 24 in all; the one with the fewest moves over the cells that need a visit wins
//!   (ties go to the first in the order rows before columns, corners SW, SE, NW, NE, splits as
//!   listed). From a corner (the default start is `[0, 0]`) a full sweep takes exactly
//!   N² − 1 moves, and a replan mid-sweep continues the same snake, so no move is wasted.
//!   From an interior start some cells are crossed twice; the cheapest candidate is taken.
//! * **Detect order.** At a cell the agent detects the type with the highest current
//!   probability first, ties to the lowest type index, each type at most once per visit, and
//!   only types with non-zero probability. Why: each Detect costs 5 and a positive ends the
//!   search at the cell (the Recover that follows costs 20 whatever the order), so the j-th
//!   detect happens only when the first j − 1 were negative, with probability
//!   1 − Σ_{i<j} p_{σ(i)}. The expected number of detects Σ_j (1 − Σ_{i<j} p_{σ(i)}) is
//!   smallest when every prefix sum is largest, i.e. in decreasing order of probability
//!   (an exchange argument: swapping adjacent types with p_a < p_b lowers one term by p_b − p_a).
//! * **When to stop at a cell.** As soon as the belief resolves the cell: on `empty` the agent
//!   moves on; on a type t it plays Recover(t). The planner predicts a Detect(t) positive only
//!   when P(positive) > 1/2; at exactly 1/2 (two values left, equally likely) it predicts
//!   negative. So from the uniform belief over `T1..T4, empty` the plan detects T1, T2, T3, T4
//!   (the last at 1/2 against `empty`) and predicts every cell empty: a full sweep; and in the
//!   Figure 2 cell (`T1..T4`, no `empty`) it plans Detect(T1), Detect(T2), Detect(T3) (the last
//!   at 1/2 against T4), after which the belief is certain on T4, then Recover(T4).
//! * **Sensor noise.** With non-zero rates a cell is never resolved by detection, so the plan
//!   stays simple: each type is detected once per visit in the order above; a positive reading
//!   triggers Recover(t) (predicted to succeed iff B(t) > 1/2); a failed Recover rules t out and
//!   the visit goes on. Cells stay in the sweep until recovered or resolved empty, so after a
//!   sweep that found too little the next plan sweeps again (the runner replans when a plan
//!   runs out before the episode is done).
//!
//! ```
//! use infogive_core::domain::Domain;
//! use infogive_sim::gridworld::{GridConfig, GridDomain};
//!
//! let mut domain = GridDomain::new(GridConfig::new(3, 1), 42).unwrap();
//! let belief = domain.initial_belief();
//! let plan = domain.plan_actions(&belief);
//! assert_eq!(plan.len(), 3 * 3 * 4 + 8); // 4 detects per cell, 8 moves
//! assert_eq!(plan[0].to_string(), "Detect(T1)");
//! ```

mod action;
mod belief;
mod config;
mod plan;

pub use action::{Dir, GridAction, GridObservation, type_name};
pub use belief::{Cell, GridBelief, RESOLVED_TOLERANCE, TIE_TOLERANCE};
pub use config::{DEFAULT_K_TYPES, GridConfig, GridError, MAX_BELIEF_VALUES, MAX_K_TYPES, MAX_N};

use belief::Model;
use infogive_core::belief::{FactoredBelief, Layout};
use infogive_core::domain::{Domain, FactorSpec, Outcome};
use infogive_core::info::InfoSpace;
use infogive_core::{CoreError, Result as CoreResult};
use plan::Planner;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Reward of a Move.
pub const MOVE_REWARD: f64 = -1.0;
/// Reward of a Detect.
pub const DETECT_REWARD: f64 = -5.0;
/// Reward of a Recover that finds an object of the given type.
pub const RECOVER_REWARD: f64 = -20.0;
/// Reward of a Recover that finds no object of the given type.
pub const RECOVER_FAIL_REWARD: f64 = -100.0;

/// The ChaCha stream of the sensor-noise RNG (the world layout uses stream 0).
const SENSOR_STREAM: u64 = 1;

/// The gridworld: the true world plus the agent's model of it.
#[derive(Debug, Clone)]
pub struct GridDomain {
    config: GridConfig,
    model: Model,
    layout: Layout,
    info_space: InfoSpace,
    /// Per cell: the type of the object there, if any.
    world: Vec<Option<usize>>,
    initial_objects: Vec<(Cell, usize)>,
    remaining: usize,
    agent: Cell,
    sensor: ChaCha8Rng,
    planner: Planner,
}

fn sensor_rng(seed: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(SENSOR_STREAM);
    rng
}

impl GridDomain {
    /// Panics with a clear message on a belief another domain made (its grid or types
    /// differ): the `Domain` methods return no error, and a belief belongs to the domain
    /// that built it.
    fn check_belief(&self, b: &GridBelief) {
        let (mine, its) = (
            (self.layout.len(), self.config.values_per_cell()),
            (b.probs.len(), b.values_per_cell()),
        );
        assert_eq!(
            its, mine,
            "a gridworld belief of (values, values per cell) = {its:?} handed to a domain of \
             {mine:?}: a belief belongs to the domain that made it"
        );
    }

    /// A random world from `seed`: M distinct uniformly random cells, uniformly random types.
    /// The same seed also seeds the sensor noise (on its own stream).
    pub fn new(config: GridConfig, seed: u64) -> Result<Self, GridError> {
        config.validate()?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let n = config.n;
        let cells = rand::seq::index::sample(&mut rng, config.cells(), config.m).into_vec();
        let objects = cells
            .into_iter()
            .map(|c| ((c / n, c % n), rng.random_range(0..config.k_types)))
            .collect();
        Self::build(config, objects, seed)
    }

    /// A world with the given objects `(cell, type index)` (`0` is T1), for tests and scripted
    /// scenarios such as Figure 2. There must be exactly `m` of them, at distinct cells of the
    /// grid, with types below `k_types`. The sensor noise is seeded with 0
    /// (see [`GridDomain::set_sensor_seed`]).
    pub fn with_objects(
        config: GridConfig,
        objects: Vec<(Cell, usize)>,
    ) -> Result<Self, GridError> {
        config.validate()?;
        if objects.len() != config.m {
            return Err(GridError::Objects(format!(
                "{} objects given, m = {}",
                objects.len(),
                config.m
            )));
        }
        let mut seen = vec![false; config.cells()];
        for &((x, y), t) in &objects {
            if x >= config.n || y >= config.n {
                return Err(GridError::Objects(format!(
                    "cell ({x}, {y}) is off the grid, allowed: coordinates in 0..={}",
                    config.n - 1
                )));
            }
            if t >= config.k_types {
                return Err(GridError::Objects(format!(
                    "type index {t} at ({x}, {y}) is out of range, allowed: 0..={} (T1..T{})",
                    config.k_types - 1,
                    config.k_types
                )));
            }
            let c = x * config.n + y;
            if seen[c] {
                return Err(GridError::Objects(format!(
                    "two objects at ({x}, {y}); objects sit at distinct cells"
                )));
            }
            seen[c] = true;
        }
        Self::build(config, objects, 0)
    }

    fn build(
        config: GridConfig,
        mut objects: Vec<(Cell, usize)>,
        seed: u64,
    ) -> Result<Self, GridError> {
        let model = Model::new(&config);
        let layout = Layout::uniform(model.cells(), model.values).map_err(internal)?;
        let k = model.k;
        let names: Vec<String> = (0..model.cells())
            .map(|c| {
                let (x, y) = model.cell(c);
                format!("({x}, {y})")
            })
            .collect();
        let info_space = InfoSpace::is_and_is_not(
            &layout,
            |_| (0..k).collect(),
            |is, c, t| {
                let kind = if is { "At" } else { "NotAt" };
                format!("{kind}(T{}, {})", t + 1, names[c])
            },
        )
        .map_err(internal)?;
        objects.sort_unstable_by_key(|&(cell, _)| model.index(cell));
        let mut world = vec![None; model.cells()];
        for &(cell, t) in &objects {
            world[model.index(cell)] = Some(t);
        }
        Ok(Self {
            agent: (config.start[0], config.start[1]),
            remaining: objects.len(),
            initial_objects: objects,
            world,
            info_space,
            layout,
            model,
            config,
            sensor: sensor_rng(seed),
            planner: Planner::default(),
        })
    }

    /// The validated configuration.
    pub fn config(&self) -> &GridConfig {
        &self.config
    }

    /// The objects still in the world, `(cell, type index)`, in cell-index order.
    pub fn objects(&self) -> Vec<(Cell, usize)> {
        self.world
            .iter()
            .enumerate()
            .filter_map(|(c, t)| t.map(|t| (self.model.cell(c), t)))
            .collect()
    }

    /// The objects the episode started with, `(cell, type index)`, in cell-index order.
    pub fn initial_objects(&self) -> &[(Cell, usize)] {
        &self.initial_objects
    }

    /// The type of the object at `cell`, if any (`None` off the grid too).
    pub fn object_at(&self, (x, y): Cell) -> Option<usize> {
        if x >= self.model.n || y >= self.model.n {
            return None;
        }
        self.world[self.model.index((x, y))]
    }

    /// The agent's true cell.
    pub fn agent(&self) -> Cell {
        self.agent
    }

    /// How many objects are still in the world.
    pub fn remaining(&self) -> usize {
        self.remaining
    }

    /// The index of `cell` among the factors: `x·N + y`.
    pub fn cell_index(&self, cell: Cell) -> usize {
        self.model.index(cell)
    }

    /// The cell of factor index `c`.
    pub fn cell_at(&self, c: usize) -> Cell {
        self.model.cell(c)
    }

    /// The layout of the human-facing belief: N² factors of `values_per_cell` values.
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// Reseeds the sensor-noise RNG.
    pub fn set_sensor_seed(&mut self, seed: u64) {
        self.sensor = sensor_rng(seed);
    }

    fn check_type(&self, action: &GridAction, t: usize) -> CoreResult<()> {
        if t < self.model.k {
            Ok(())
        } else {
            Err(CoreError::Domain(format!(
                "{action}: type is out of range, allowed: T1..T{}",
                self.model.k
            )))
        }
    }
}

fn internal(e: CoreError) -> GridError {
    GridError::Objects(format!("internal: {e}"))
}

impl Domain for GridDomain {
    type Action = GridAction;
    type Observation = GridObservation;
    type Belief = GridBelief;

    fn name(&self) -> &str {
        "gridworld"
    }

    fn factors(&self) -> Vec<FactorSpec> {
        let mut values: Vec<String> = (0..self.model.k).map(type_name).collect();
        if self.model.empty_value {
            values.push("empty".into());
        }
        (0..self.model.cells())
            .map(|c| {
                let (x, y) = self.model.cell(c);
                FactorSpec {
                    name: format!("({x}, {y})"),
                    values: values.clone(),
                }
            })
            .collect()
    }

    fn info_space(&self) -> &InfoSpace {
        &self.info_space
    }

    fn initial_belief(&mut self) -> GridBelief {
        self.model
            .uniform((self.config.start[0], self.config.start[1]))
    }

    fn human_facing(&self, belief: &GridBelief) -> FactoredBelief {
        self.check_belief(belief);
        FactoredBelief::from_flat(
            self.layout.clone(),
            belief.probs.clone(),
            "gridworld belief",
        )
        .expect("the Bayes filter keeps every cell normalized")
    }

    fn plan_actions(&mut self, belief: &GridBelief) -> Vec<GridAction> {
        self.check_belief(belief);
        self.planner.plan(&self.model, belief)
    }

    fn predict(&mut self, belief: &GridBelief, action: &GridAction) -> GridObservation {
        self.check_belief(belief);
        self.model.predict(belief, action)
    }

    fn update(
        &mut self,
        belief: &GridBelief,
        action: &GridAction,
        observation: &GridObservation,
    ) -> GridBelief {
        self.check_belief(belief);
        let mut next = belief.clone();
        self.model.update_in_place(&mut next, action, observation);
        next
    }

    fn update_in_place(
        &mut self,
        belief: &mut GridBelief,
        action: &GridAction,
        observation: &GridObservation,
    ) {
        self.check_belief(belief);
        self.model.update_in_place(belief, action, observation);
    }

    fn violates(&self, predicted: &GridObservation, actual: &GridObservation) -> bool {
        predicted != actual
    }

    fn execute(&mut self, action: &GridAction) -> CoreResult<Outcome<GridObservation>> {
        let c = self.model.index(self.agent);
        match *action {
            GridAction::Move(d) => {
                let Some(next) = d.step(self.agent, self.model.n) else {
                    let (x, y) = self.agent;
                    return Err(CoreError::Domain(format!(
                        "{action} from ({x}, {y}) leaves the {n}×{n} grid",
                        n = self.model.n
                    )));
                };
                self.agent = next;
                Ok(Outcome {
                    observation: GridObservation::Moved,
                    reward: MOVE_REWARD,
                })
            }
            GridAction::Detect(t) => {
                self.check_type(action, t)?;
                let present = self.world[c] == Some(t);
                let flip = if present {
                    self.model.fnr
                } else {
                    self.model.fp
                };
                let flipped = flip > 0.0 && self.sensor.random_bool(flip);
                Ok(Outcome {
                    observation: GridObservation::Detect(present != flipped),
                    reward: DETECT_REWARD,
                })
            }
            GridAction::Recover(t) => {
                self.check_type(action, t)?;
                let found = self.world[c] == Some(t);
                if found {
                    self.world[c] = None;
                    self.remaining -= 1;
                }
                Ok(Outcome {
                    observation: GridObservation::Recover(found),
                    reward: if found {
                        RECOVER_REWARD
                    } else {
                        RECOVER_FAIL_REWARD
                    },
                })
            }
        }
    }

    fn is_done(&self) -> bool {
        self.remaining == 0
    }
}
