//! Actions and observations of the gridworld (§6.1).

use std::fmt;

/// A cardinal direction. `N` is +y, `S` is −y, `E` is +x, `W` is −x.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Dir {
    /// North: y + 1.
    N,
    /// South: y − 1.
    S,
    /// East: x + 1.
    E,
    /// West: x − 1.
    W,
}

impl Dir {
    /// All four directions.
    pub const ALL: [Dir; 4] = [Dir::N, Dir::S, Dir::E, Dir::W];

    /// The cell one step from `cell` in this direction on an `n`×`n` grid, or `None` off the grid.
    pub fn step(self, (x, y): (usize, usize), n: usize) -> Option<(usize, usize)> {
        match self {
            Dir::N if y + 1 < n => Some((x, y + 1)),
            Dir::S if y > 0 => Some((x, y - 1)),
            Dir::E if x + 1 < n => Some((x + 1, y)),
            Dir::W if x > 0 => Some((x - 1, y)),
            _ => None,
        }
    }
}

impl fmt::Display for Dir {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Dir::N => "N",
            Dir::S => "S",
            Dir::E => "E",
            Dir::W => "W",
        })
    }
}

/// The name of type index `t` (0-based): `T1` for 0.
pub fn type_name(t: usize) -> String {
    format!("T{}", t as u128 + 1)
}

/// An environment action. Types are 0-based indices: `Detect(0)` displays as `Detect(T1)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum GridAction {
    /// Move one cell (reward −1). Moving off the grid is an invalid action.
    Move(Dir),
    /// Detect whether an object of this type is at the agent's cell (reward −5).
    Detect(usize),
    /// Recover an object of this type at the agent's cell (reward −20 if one is there, else −100).
    Recover(usize),
}

impl fmt::Display for GridAction {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GridAction::Move(d) => write!(f, "Move({d})"),
            GridAction::Detect(t) => write!(f, "Detect(T{})", *t as u128 + 1),
            GridAction::Recover(t) => write!(f, "Recover(T{})", *t as u128 + 1),
        }
    }
}

/// What the agent observes after an action.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum GridObservation {
    /// A move happened (moves are deterministic).
    Moved,
    /// The (possibly noisy) sensor reading of a Detect: `true` means "present".
    Detect(bool),
    /// Whether a Recover succeeded (the reward tells, so this is noise-free).
    Recover(bool),
}

impl fmt::Display for GridObservation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            GridObservation::Moved => "moved",
            GridObservation::Detect(true) => "positive",
            GridObservation::Detect(false) => "negative",
            GridObservation::Recover(true) => "recovered",
            GridObservation::Recover(false) => "failed",
        })
    }
}
