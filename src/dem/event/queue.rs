//! The event queue: a complete binary tournament tree over the particles (Marín, Risso &
//! Cordero, J. Comput. Phys. 109, 306 (1993)). Leaf `i` holds the time of particle `i`'s
//! one pending event; every internal node holds the earlier of its two children, ties
//! going to the lower particle index, so the root is the next event and the order of
//! events is a function of the event times alone (the same after a rebuild from a
//! checkpoint). An update walks one leaf-to-root path: `O(log N)`.
//!
//! Each node stores its winner's time beside its index, so that the walk reads only the
//! siblings on the path (the nodes near the root stay in cache, those near the leaf are
//! next to it in memory), never the time of a winner looked up elsewhere: at N = 10⁶ the
//! winners are scattered over 8 MB of times, one cache miss per level.

/// Levels of a leaf's path that [`Tree::prefetch_path`] asks for: the 2¹⁴ nodes (256 KiB)
/// nearest the root stay in a core's cache, the rest of a 10⁶-leaf tree does not.
const PREFETCH_LEVELS: usize = 8;

/// One node: the winner's event time and index.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Node {
    t: f64,
    i: u32,
}

/// The earlier of two nodes, ties to the lower index.
#[inline(always)]
fn winner(a: Node, b: Node) -> Node {
    if b.t < a.t || (b.t == a.t && b.i < a.i) {
        b
    } else {
        a
    }
}

/// The tournament tree.
#[derive(Debug, Clone)]
pub struct Tree {
    /// Number of leaves rounded up to a power of two.
    size: usize,
    /// Node 1 is the root, leaves at `size..2 size` (time `+∞` for none and for padding).
    node: Vec<Node>,
}

impl Tree {
    /// A tree over `n` particles with the given event times.
    pub fn new(times: &[f64]) -> Self {
        let n = times.len().max(1);
        let size = n.next_power_of_two();
        let none = Node {
            t: f64::INFINITY,
            i: 0,
        };
        let mut tree = Tree {
            size,
            node: super::cache::huge_pages(&vec![none; 2 * size]),
        };
        tree.reset(times.iter().copied());
        tree
    }

    /// Set every leaf anew, from `times` (the leaves beyond them to `+∞`), in place.
    pub fn reset(&mut self, times: impl Iterator<Item = f64>) {
        let size = self.size;
        let mut times = times;
        for i in 0..size {
            self.node[size + i] = Node {
                t: times.next().unwrap_or(f64::INFINITY),
                i: i as u32,
            };
        }
        for k in (1..size).rev() {
            self.node[k] = winner(self.node[2 * k], self.node[2 * k + 1]);
        }
    }

    /// Set particle `i`'s event time.
    #[inline]
    pub fn set(&mut self, i: usize, t: f64) {
        let mut k = self.size + i;
        self.node[k].t = t;
        while k > 1 {
            let w = winner(self.node[k & !1], self.node[k | 1]);
            k >>= 1;
            self.node[k] = w;
        }
    }

    /// Start loading the lowest levels of leaf `i`'s path, where an update of `i` misses
    /// the cache (the levels near the root stay in it); the prefetch hint of the event engine.
    #[inline]
    pub fn prefetch_path(&self, i: usize) {
        let mut k = self.size + i;
        for _ in 0..PREFETCH_LEVELS {
            if k == 0 {
                break;
            }
            super::cache::prefetch(&self.node[k]);
            k >>= 1;
        }
    }

    /// The particle with the earliest event and its time.
    #[inline]
    pub fn first(&self) -> (usize, f64) {
        let r = self.node[1];
        (r.i as usize, r.t)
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

    #[test]
    fn updates_agree_with_a_rebuild_and_a_linear_scan() {
        // random updates of a 37-leaf tree (not a power of two), with repeated times for
        // ties: after each, the root equals both a fresh tree's root and the minimum by scan
        let mut times = vec![f64::INFINITY; 37];
        let mut t = Tree::new(&times);
        let mut s: u64 = 0x9e37_79b9_7f4a_7c15;
        for _ in 0..2000 {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let i = (s % 37) as usize;
            let v = ((s >> 8) % 11) as f64;
            times[i] = if v == 10.0 { f64::INFINITY } else { v };
            t.set(i, times[i]);
            let scan = (0..37)
                .min_by(|&a, &b| times[a].partial_cmp(&times[b]).unwrap().then(a.cmp(&b)))
                .unwrap();
            assert_eq!(t.first(), Tree::new(&times).first());
            assert_eq!(t.first(), (scan, times[scan]));
        }
    }
}
