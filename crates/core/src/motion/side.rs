//! Which side of the body: the one type the classifier, the generator and the rig share.

use serde::{Deserialize, Serialize};

/// Index of the left side in per-side arrays (`[left, right]`).
pub const LEFT: usize = 0;
/// Index of the right side in per-side arrays (`[left, right]`).
pub const RIGHT: usize = 1;

/// Which side of the body.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    /// The left side.
    Left,
    /// The right side.
    Right,
    /// Both sides (or neither side more).
    Both,
}

impl Side {
    /// `left`, `right`, `both`: the word captions and class names use.
    pub fn name(&self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
            Side::Both => "both",
        }
    }

    /// The per-side array indices it covers ([`LEFT`], [`RIGHT`], or both).
    pub fn indices(&self) -> &'static [usize] {
        match self {
            Side::Left => &[LEFT],
            Side::Right => &[RIGHT],
            Side::Both => &[LEFT, RIGHT],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_indices_agree() {
        for (s, name, idx) in [
            (Side::Left, "left", &[0][..]),
            (Side::Right, "right", &[1]),
            (Side::Both, "both", &[0, 1]),
        ] {
            assert_eq!((s.name(), s.indices()), (name, idx));
            let json = serde_json::to_string(&s).unwrap();
            assert_eq!(json, format!("\"{name}\""));
        }
    }
}
