//! The simulation box: bounds and periodic axes.

use crate::state::V3;

/// Box bounds and periodicity per axis. Non-periodic axes are open: the bounds only seed the
/// spatial hash, particles may leave them.
#[derive(Clone, Debug)]
pub struct Domain {
    /// Lower corner, m.
    pub min: V3,
    /// Upper corner, m.
    pub max: V3,
    /// Periodic flags for x, y, z.
    pub periodic: [bool; 3],
    /// True when some axis is periodic.
    any: bool,
    /// Period per axis (0 on open axes).
    len: [f64; 3],
    /// 1 / period (0 on open axes).
    inv: [f64; 3],
}

impl Domain {
    /// A domain with the given corners and periodic axes.
    pub fn new(min: V3, max: V3, periodic: [bool; 3]) -> Self {
        let mut len = [0.0; 3];
        let mut inv = [0.0; 3];
        for k in 0..3 {
            if periodic[k] {
                len[k] = max[k] - min[k];
                inv[k] = 1.0 / len[k];
            }
        }
        Domain { min, max, periodic, any: periodic.iter().any(|&p| p), len, inv }
    }

    /// An open domain (no periodic axis).
    pub fn open() -> Self {
        Domain::new(V3::zeros(), V3::zeros(), [false; 3])
    }

    /// True if some axis is periodic.
    pub fn any_periodic(&self) -> bool {
        self.any
    }

    /// Period of axis k (0 when open).
    pub fn period(&self, k: usize) -> f64 {
        self.len[k]
    }

    /// Minimum-image displacement a - b.
    #[inline(always)]
    pub fn delta(&self, a: &V3, b: &V3) -> V3 {
        let mut d = a - b;
        if !self.any {
            return d;
        }
        for k in 0..3 {
            // round() is a library call on baseline x86-64; most pairs need no image shift
            if (d[k] * self.inv[k]).abs() > 0.5 {
                d[k] -= self.len[k] * (d[k] * self.inv[k]).round();
            }
        }
        d
    }

    /// Wraps a position into [min, max) on periodic axes.
    #[inline(always)]
    pub fn wrap(&self, x: &mut V3) {
        if !self.any {
            return;
        }
        for k in 0..3 {
            if self.periodic[k] {
                let t = ((x[k] - self.min[k]) * self.inv[k]).floor();
                x[k] -= t * self.len[k];
                if x[k] >= self.max[k] {
                    x[k] = self.min[k];
                }
            }
        }
    }
}
