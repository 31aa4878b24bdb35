//! Sampled points of the excluded surfaces lie on the surface with the right normal and
//! lever arms, checked against parry3d's independent segment–segment queries.

use haff::geometry::Rod;
use haff::geometry::excluded::{RrPiece, RrSurface, RsPiece, RsSurface};
use nalgebra::{Isometry3, Point3, Vector3};
use parry3d_f64::query::{self, ClosestPoints};
use parry3d_f64::shape::{Ball, Segment};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

fn segment(centre: Vector3<f64>, u: Vector3<f64>, half: f64) -> Segment {
    Segment::new(
        Point3::from(centre - u * half),
        Point3::from(centre + u * half),
    )
}

/// Closest points of two shapes at the identity pose (parry's GJK/segment routines).
fn closest(
    a: &dyn parry3d_f64::shape::Shape,
    b: &dyn parry3d_f64::shape::Shape,
) -> (Point3<f64>, Point3<f64>) {
    let id = Isometry3::identity();
    match query::closest_points(&id, a, &id, b, 10.0).unwrap() {
        ClosestPoints::WithinMargin(p, q) => (p, q),
        other => panic!("shapes should be separated: {other:?}"),
    }
}

/// Tolerances: the constructions are exact up to f64 round-off of O(10) operations on
/// O(1) lengths, so 1e-12 for distances; parry's segment–segment routine is exact up to
/// round-off too except for nearly parallel segments, where the closest points are
/// ill-conditioned (not the distance and the normal, which stay well defined).
const DIST_TOL: f64 = 1e-12;

fn check_rr(rod: &Rod, p: &haff::geometry::excluded::RrPoint) {
    let lh = rod.half_length();
    let s1 = segment(Vector3::zeros(), p.u1, lh);
    let s2 = segment(p.centre2, p.u2, lh);
    let d = query::distance(&Isometry3::identity(), &s1, &Isometry3::identity(), &s2).unwrap();
    assert!(
        (d - 2.0 * rod.radius).abs() < DIST_TOL,
        "{:?}: distance {d} vs {} {p:?}",
        p.piece,
        2.0 * rod.radius
    );
    // The normal is the gradient of the segment distance in the centre position: the
    // directional derivative along n must be 1 (|∇dist| = 1); central difference error
    // O(h²/r + ε/h) ≈ 1e-10 at h = 1e-5. Well conditioned even for parallel rods.
    let h = 1e-5;
    let dist_at = |c: Vector3<f64>| {
        query::distance(
            &Isometry3::identity(),
            &s1,
            &Isometry3::identity(),
            &segment(c, p.u2, lh),
        )
        .unwrap()
    };
    let slope = (dist_at(p.centre2 + p.normal * h) - dist_at(p.centre2 - p.normal * h)) / (2.0 * h);
    assert!(
        (slope - 1.0).abs() < 1e-6,
        "{:?}: slope {slope} {p:?}",
        p.piece
    );
    if p.u1.cross(&p.u2).norm() <= 0.1 {
        // nearly parallel: parry's closest points are ill-conditioned, stop here
        return;
    }
    let (c1, c2) = closest(&s1, &s2);
    let n = (c2 - c1).normalize();
    assert!(
        (n - p.normal).norm() < 1e-7,
        "{:?}: normal {:?} vs {p:?}",
        p.piece,
        n.as_slice()
    );
    {
        // unique closest points: the lever arms follow from parry's points
        let a1 = c1.coords.cross(&n).norm_squared();
        let a2 = (c2.coords - p.centre2).cross(&n).norm_squared();
        assert!(
            (a1 - p.a1_sq).abs() < 1e-9 && (a2 - p.a2_sq).abs() < 1e-9,
            "{:?}: {a1} {a2} vs {} {}",
            p.piece,
            p.a1_sq,
            p.a2_sq
        );
    }
    assert!(p.s1.abs() <= lh * (1.0 + 1e-15) && p.s2.abs() <= lh * (1.0 + 1e-15));
}

#[test]
fn rod_rod_points_lie_on_the_excluded_surface() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    for xi in [1.0 + 1e-6, 1.3, 3.0, 50.0] {
        let rod = Rod::new(xi).unwrap();
        let surf = RrSurface::new(rod);
        for _ in 0..3000 {
            check_rr(&rod, &surf.sample(&mut rng));
        }
        // parallel, anti-parallel and nearly parallel rods on every piece
        for piece in [RrPiece::Edge, RrPiece::Vertex] {
            for c in [1.0, 1.0 - 1e-12, 1.0 - 1e-6] {
                for _ in 0..300 {
                    check_rr(&rod, &surf.sample_on(piece, c, &mut rng));
                }
            }
        }
        for c in [1.0 - 1e-12, 1.0 - 1e-6] {
            for _ in 0..300 {
                check_rr(&rod, &surf.sample_on(RrPiece::Face, c, &mut rng));
            }
        }
    }
}

#[test]
fn rod_sphere_points_lie_on_the_excluded_surface() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(8);
    for xi in [1.0 + 1e-6, 2.0, 50.0] {
        let rod = Rod::new(xi).unwrap();
        let surf = RsSurface::new(rod);
        for _ in 0..3000 {
            let p = surf.sample(&mut rng);
            let seg = segment(Vector3::zeros(), p.u, rod.half_length());
            // distance from the rod's core segment to the sphere centre is R = r + σ
            let ball = Ball::new(1e-9);
            let id = Isometry3::identity();
            let at = Isometry3::translation(p.centre2.x, p.centre2.y, p.centre2.z);
            let d = query::distance(&id, &seg, &at, &ball).unwrap() + 1e-9;
            assert!(
                (d - rod.rs_contact_radius()).abs() < 1e-9,
                "{:?}: {d}",
                p.piece
            );
            let (c1, _) = closest(
                &seg,
                &Segment::new(Point3::from(p.centre2), Point3::from(p.centre2)),
            );
            let n = (p.centre2 - c1.coords).normalize();
            assert!((n - p.normal).norm() < 1e-9);
            assert!((c1.coords.cross(&n).norm_squared() - p.a1_sq).abs() < 1e-9);
            let _ = RsPiece::ALL;
        }
    }
}

#[test]
fn pieces_are_drawn_in_proportion_to_their_area() {
    // Binomial counts: |count − N p| < 4 √(N p (1−p)).
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
    let rod = Rod::new(3.0).unwrap();
    let surf = RrSurface::new(rod);
    let n = 100_000;
    let mut counts = [0usize; 3];
    for _ in 0..n {
        let piece = surf.sample(&mut rng).piece;
        counts[RrPiece::ALL.iter().position(|&q| q == piece).unwrap()] += 1;
    }
    for (i, piece) in RrPiece::ALL.iter().enumerate() {
        let p = surf.piece_area(*piece) / surf.area();
        let sd = (n as f64 * p * (1.0 - p)).sqrt();
        assert!(
            (counts[i] as f64 - n as f64 * p).abs() < 4.0 * sd,
            "{piece:?}"
        );
    }
}
