//! The event queue: a complete binary tournament tree over the particles (Marín, Risso &
//! Cordero, J. Comput. Phys. 109, 306 (1993)). Leaf `i` holds the time of particle `i`'s
//! one pending event; every internal node holds the earlier of its two children, ties
//! going to the lower particle index, so the root is the next event and the order of
//! events is a function of the event times alone (the same after a rebuild from a
//! checkpoint). An update walks one leaf-to-root path: `O(log N)`.

/// The tournament tree.
#[derive(Debug, Clone)]
pub struct Tree {
    /// Number of leaves rounded up to a power of two.
    size: usize,
    /// Event time of each particle (`+∞` for none and for padding leaves).
    time: Vec<f64>,
    /// Winner (particle index) of each node; node 1 is the root, leaves at `size..2 size`.
    node: Vec<u32>,
}

impl Tree {
    /// A tree over `n` particles with the given event times.
    pub fn new(times: &[f64]) -> Self {
        let n = times.len().max(1);
        let size = n.next_power_of_two();
        let mut time = vec![f64::INFINITY; size];
        time[..times.len()].copy_from_slice(times);
        let mut node = vec![0u32; 2 * size];
        for i in 0..size {
            node[size + i] = i as u32;
        }
        let mut t = Tree { size, time, node };
        for k in (1..size).rev() {
            t.node[k] = t.winner(t.node[2 * k], t.node[2 * k + 1]);
        }
        t
    }

    #[inline(always)]
    fn winner(&self, a: u32, b: u32) -> u32 {
        let (ta, tb) = (self.time[a as usize], self.time[b as usize]);
        if tb < ta || (tb == ta && b < a) { b } else { a }
    }

    /// Set particle `i`'s event time.
    #[inline]
    pub fn set(&mut self, i: usize, t: f64) {
        self.time[i] = t;
        let mut k = (self.size + i) >> 1;
        while k >= 1 {
            self.node[k] = self.winner(self.node[2 * k], self.node[2 * k + 1]);
            k >>= 1;
        }
    }

    /// The particle with the earliest event and its time.
    #[inline]
    pub fn first(&self) -> (usize, f64) {
        let i = self.node[1] as usize;
        (i, self.time[i])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_root_is_the_earliest_with_ties_to_the_lower_index() {
        let mut t = Tree::new(&[3.0, 1.0, 2.0, 1.0, 5.0]);
        assert_eq!(t.first(), (1, 1.0));
        t.set(1, 4.0);
        assert_eq!(t.first(), (3, 1.0));
        t.set(4, 0.5);
        assert_eq!(t.first(), (4, 0.5));
        t.set(4, f64::INFINITY);
        t.set(3, 9.0);
        assert_eq!(t.first(), (2, 2.0));
    }
}
