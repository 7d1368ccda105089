//! Axis-aligned bounding boxes: the bounds the builder bins and the traversal tests.

use glam::Vec3;

/// An axis-aligned box. `min > max` on any axis means empty (see [`Aabb::empty`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    pub min: Vec3,
    pub max: Vec3,
}

impl Aabb {
    /// The identity of [`Aabb::union`]: contains nothing, and any box grown by it is unchanged.
    pub fn empty() -> Self {
        Self {
            min: Vec3::splat(f32::INFINITY),
            max: Vec3::splat(f32::NEG_INFINITY),
        }
    }

    /// The tightest box around a triangle.
    pub fn from_triangle(tri: &[Vec3; 3]) -> Self {
        Self {
            min: tri[0].min(tri[1]).min(tri[2]),
            max: tri[0].max(tri[1]).max(tri[2]),
        }
    }

    /// True when the box holds no point.
    pub fn is_empty(&self) -> bool {
        self.min.cmpgt(self.max).any()
    }

    /// Enlarges the box to include `p`.
    pub fn grow(&mut self, p: Vec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }

    /// The smallest box containing both.
    pub fn union(&self, other: &Aabb) -> Aabb {
        Aabb {
            min: self.min.min(other.min),
            max: self.max.max(other.max),
        }
    }

    /// The box's centre, computed as `min/2 + max/2` so that boxes near `±f32::MAX` do not
    /// overflow to infinity.
    pub fn centroid(&self) -> Vec3 {
        self.min * 0.5 + self.max * 0.5
    }

    /// Side lengths; zero for an empty box.
    pub fn extent(&self) -> Vec3 {
        if self.is_empty() {
            Vec3::ZERO
        } else {
            self.max - self.min
        }
    }

    /// Surface area; zero for an empty box. May be infinite for boxes spanning most of the f32
    /// range, which is why the statistics use [`Aabb::surface_area_f64`] (and the builder
    /// scales each node's boxes first).
    pub fn surface_area(&self) -> f32 {
        self.surface_area_f64() as f32
    }

    /// Surface area in f64: the sides of any f32 box square to well within f64's range, so a SAH
    /// cost never sees an infinite area (and never computes inf/inf).
    pub fn surface_area_f64(&self) -> f64 {
        if self.is_empty() {
            return 0.0;
        }
        let dx = f64::from(self.max.x) - f64::from(self.min.x);
        let dy = f64::from(self.max.y) - f64::from(self.min.y);
        let dz = f64::from(self.max.z) - f64::from(self.min.z);
        2.0 * (dx * dy + dy * dz + dz * dx)
    }

    /// True when `other` lies inside this box (boundary included); an empty `other` always does.
    pub fn contains(&self, other: &Aabb) -> bool {
        other.is_empty() || (self.min.cmple(other.min).all() && other.max.cmple(self.max).all())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_is_union_identity() {
        let b = Aabb::from_triangle(&[Vec3::ZERO, Vec3::X, Vec3::new(0.0, 2.0, 3.0)]);
        assert_eq!(Aabb::empty().union(&b), b);
        assert!(Aabb::empty().is_empty());
        assert_eq!(Aabb::empty().surface_area(), 0.0);
        assert!(b.contains(&Aabb::empty()));
    }

    #[test]
    fn area_and_centroid() {
        let b = Aabb {
            min: Vec3::ZERO,
            max: Vec3::new(1.0, 2.0, 3.0),
        };
        // 2 * (1*2 + 2*3 + 3*1) = 22
        assert_eq!(b.surface_area(), 22.0);
        assert_eq!(b.centroid(), Vec3::new(0.5, 1.0, 1.5));
        let mut g = Aabb::empty();
        g.grow(Vec3::ZERO);
        g.grow(Vec3::new(1.0, 2.0, 3.0));
        assert_eq!(g, b);
    }

    #[test]
    fn huge_boxes_stay_finite() {
        let b = Aabb {
            min: Vec3::splat(-f32::MAX),
            max: Vec3::splat(f32::MAX),
        };
        assert_eq!(b.centroid(), Vec3::ZERO);
        assert!(b.surface_area_f64().is_finite());
        assert!(b.surface_area_f64() > 0.0);
    }
}
