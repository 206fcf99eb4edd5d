//! Simplifying the convex hulls that collision meshes become.
//!
//! A hull straight from an STL keeps every extreme vertex of the mesh (200-280 on the paper's
//! robot), and rapier walks them all every step for bounding boxes and support points. A hull
//! of a few dozen well-chosen vertices gives the same contacts for a walking robot at a
//! fraction of the cost. The vertices are chosen greedily: start from a few far-apart
//! vertices, then keep adding the vertex that lies farthest outside the current hull, until
//! every vertex is within [`HULL_TOLERANCE`] or [`MAX_HULL_VERTICES`] are kept. The result is
//! deterministic and lies inside the original; [`simplify`] reports by how much.

use rapier3d::math::{Real, Vector};
use rapier3d::prelude::SharedShape;

/// Most vertices a collision hull keeps.
pub const MAX_HULL_VERTICES: usize = 48;
/// Distance (m) within which a dropped vertex counts as kept.
pub const HULL_TOLERANCE: Real = 0.001;
/// Vertices chosen by farthest-point sampling before the greedy refinement.
const SEED_VERTICES: usize = 8;

/// A simplified hull and the largest distance (m) by which it falls inside the original.
pub struct Simplified {
    pub shape: SharedShape,
    pub deviation: Real,
}

/// Simplifies a convex polyhedron of more than `max_vertices` vertices; `None` if the shape
/// is not such a hull, is small enough already, or its vertices are degenerate.
pub fn simplify(shape: &SharedShape, max_vertices: usize) -> Option<Simplified> {
    let points = shape.as_convex_polyhedron()?.points();
    if points.len() <= max_vertices {
        return None;
    }
    let mut kept = farthest_points(points, SEED_VERTICES.min(max_vertices));
    loop {
        let hull = SharedShape::convex_hull(&kept)?;
        let (farthest, deviation) = points
            .iter()
            .map(|p| (*p, (hull.project_local_point(*p, true).point - *p).length()))
            .fold(
                (Vector::ZERO, 0.0),
                |best, c| if c.1 > best.1 { c } else { best },
            );
        // The hull algorithm may merge a nearly coplanar vertex away again: no progress then.
        let stuck = kept.contains(&farthest);
        if deviation <= HULL_TOLERANCE || kept.len() >= max_vertices || stuck {
            return Some(Simplified {
                shape: hull,
                deviation,
            });
        }
        kept.push(farthest);
    }
}

/// `count` points of `points`, each the farthest from those already chosen, starting from the
/// point farthest from the centroid.
fn farthest_points(points: &[Vector], count: usize) -> Vec<Vector> {
    let centroid = points.iter().copied().sum::<Vector>() / points.len() as Real;
    let mut distance: Vec<Real> = points.iter().map(|p| (*p - centroid).length()).collect();
    let mut kept = Vec::with_capacity(count);
    for _ in 0..count {
        let (next, _) = distance
            .iter()
            .enumerate()
            .fold(
                (0, Real::MIN),
                |best, (i, d)| if *d > best.1 { (i, *d) } else { best },
            );
        let chosen = points[next];
        kept.push(chosen);
        for (d, p) in distance.iter_mut().zip(points) {
            *d = d.min((*p - chosen).length());
        }
    }
    kept
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_dense_sphere_hull_shrinks_to_the_limit_and_stays_close() {
        let mut points = Vec::new();
        for i in 0..20 {
            for j in 0..20 {
                let (theta, phi) = (i as Real * 0.314, j as Real * 0.157 + 0.05);
                points.push(Vector::new(
                    phi.sin() * theta.cos(),
                    phi.sin() * theta.sin(),
                    phi.cos(),
                ));
            }
        }
        let hull = SharedShape::convex_hull(&points).unwrap();
        let simplified = simplify(&hull, 32).unwrap();
        let kept = simplified
            .shape
            .as_convex_polyhedron()
            .unwrap()
            .points()
            .len();
        assert!(kept <= 32, "{kept} vertices");
        // 32 vertices spread over a unit sphere leave gaps of about a tenth of its radius.
        assert!(
            simplified.deviation < 0.15,
            "deviation {}",
            simplified.deviation
        );
        assert!(simplify(&simplified.shape, 32).is_none());
    }
}
