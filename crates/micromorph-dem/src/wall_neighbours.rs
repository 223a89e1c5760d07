//! The grains that may touch a wall or a kinematic body before the pair list's next build.
//!
//! Most grains of a bed touch no wall: on a settled box of 20 000 spheres the per-grain pass
//! over 5 walls took 16 % of the step, nearly all of it culling grains far from every wall. A
//! full pass, on the steps the pair list is rebuilt (and whenever the cover below has
//! lapsed), lists the grains within a margin of some wall or body; the steps between visit
//! only those, and give the same bits (every other grain has no wall or body contact, adds
//! nothing, and its histories were cleared by the full pass).
//!
//! The margin is `1.5 × skin`. Between pair-list builds no grain moves more than `skin/2`
//! from where the list was built, so less than `skin` from where a full pass between builds
//! saw it; a list lapses once a kinematic body has moved `skin/2` from where it saw that
//! body, or any wall, body shape, the skin or the number of grains has changed.

use glam::DVec3;

use crate::config::{KinematicBody, Wall};

/// How far beyond touching (m, in units of the skin) a grain is listed.
pub(crate) const MARGIN_IN_SKINS: f64 = 1.5;

/// The grains near some wall or kinematic body, by chunk of grains, and what the list was
/// made for.
#[derive(Clone, Debug)]
pub(crate) struct WallNeighbours {
    grains: usize,
    skin: f64,
    walls: Vec<Wall>,
    /// Each body's position (m) and semi-axes (m) when the list was made.
    bodies: Vec<(DVec3, DVec3)>,
    /// Grain indices, ascending.
    list: Vec<u32>,
    /// Where each chunk's grains start in `list` (one entry more than chunks).
    chunk_start: Vec<usize>,
}

impl WallNeighbours {
    /// The list from each chunk's near grains (in chunk order, each ascending), made for
    /// these walls and bodies, `grains` grains and this skin (m).
    pub(crate) fn new(
        chunks: impl IntoIterator<Item = Vec<u32>>,
        grains: usize,
        skin: f64,
        walls: &[Wall],
        bodies: &[KinematicBody],
    ) -> Self {
        let (mut list, mut chunk_start) = (Vec::new(), vec![0]);
        for c in chunks {
            list.extend_from_slice(&c);
            chunk_start.push(list.len());
        }
        WallNeighbours {
            grains,
            skin,
            walls: walls.to_vec(),
            bodies: bodies.iter().map(|b| (b.position, b.semi_axes)).collect(),
            list,
            chunk_start,
        }
    }

    /// True while the list still holds every grain that can touch a wall or body, given that
    /// no grain has moved more than `skin/2` since the pair list's build (the caller's part).
    pub(crate) fn covers(
        &self,
        grains: usize,
        skin: f64,
        walls: &[Wall],
        bodies: &[KinematicBody],
    ) -> bool {
        grains == self.grains
            && skin == self.skin
            && walls == self.walls.as_slice()
            && bodies.len() == self.bodies.len()
            && bodies.iter().zip(&self.bodies).all(|(b, (at, axes))| {
                b.semi_axes == *axes && b.position.distance_squared(*at) <= 0.25 * skin * skin
            })
    }

    /// The listed grains of chunk `c`, ascending.
    pub(crate) fn chunk(&self, c: usize) -> &[u32] {
        &self.list[self.chunk_start[c]..self.chunk_start[c + 1]]
    }
}
