//! §13 fix for unwelded seams (issue rows "teapot": a mesh built of patches whose shared edges are duplicated
//! vertices): boundary vertices that coincide in the rest move as one. Each patch of such a mesh is its own
//! connected component with free boundaries, so the relaxation restores every patch's shape but not where it
//! sits; patches drift apart, open their seams and swing their corners away (8 mean edges on the teapot with
//! strong noise). After every Jacobi iteration each group of coincident rest vertices takes the mean of its
//! members' new positions, which closes the seams and couples the patches into one surface (the mean of the two
//! half-disk updates of a seam vertex is close to the update of the welded full star).

use crate::stencil::Stencils;
use glam::DVec3;
use std::collections::HashMap;

/// Distance (in mean rest edge lengths) below which two rest vertices count as one.
pub const SEAM_TOLERANCE: f64 = 1e-6;

/// Groups of boundary vertices that coincide in the rest (each group has at least two members).
#[derive(Debug, Clone, Default)]
pub struct Seams {
    /// Members of all groups, group after group.
    members: Vec<u32>,
    /// Start of each group in `members`, plus the end.
    starts: Vec<u32>,
    /// Per vertex: true for a member of a group (empty when there are no groups).
    member: Vec<bool>,
}

impl Seams {
    /// True when a run with `s` welds these seams (`Settings::weld_seams`, seams present, boundaries not pinned).
    #[inline]
    pub(crate) fn welds(&self, s: &crate::settings::Settings) -> bool {
        s.weld_seams && !s.pin_boundary && !self.is_empty()
    }

    /// Weld the seams of an iteration's new points `y` (from `x`) when `welding`; the longest step² with the welded
    /// vertices' motion measured after the weld (the loops leave them out of `longest2`, since their members' own
    /// steps can cancel).
    pub(crate) fn weld_step(
        &self,
        mask: Option<&[f64]>,
        welding: bool,
        x: &[DVec3],
        y: &mut [DVec3],
        longest2: f64,
    ) -> f64 {
        if !welding {
            return longest2;
        }
        self.weld(y, mask);
        longest2.max(self.longest_motion(x, y).powi(2))
    }

    /// The coincident boundary vertices of `rest` (within [`SEAM_TOLERANCE`] × `mean_edge`); frozen vertices take
    /// no part.
    pub fn find(stencils: &Stencils, rest: &[DVec3], mean_edge: f64) -> Seams {
        let tolerance = SEAM_TOLERANCE * mean_edge;
        let candidates: Vec<u32> = (0..stencils.len())
            .filter(|&i| stencils.is_boundary(i) && !stencils.is_frozen(i))
            .map(|i| i as u32)
            .collect();
        if candidates.len() < 2 || tolerance.is_nan() || tolerance <= 0.0 {
            return Seams::default();
        }
        // Cells of side `tolerance`: coincident points are in the same or a neighbouring cell.
        let cell = |p: DVec3| (p / tolerance).floor().as_i64vec3();
        let mut grid: HashMap<glam::I64Vec3, Vec<u32>> = HashMap::new();
        for &i in &candidates {
            grid.entry(cell(rest[i as usize])).or_default().push(i);
        }
        let mut parent: Vec<u32> = (0..stencils.len() as u32).collect();
        fn root(parent: &mut [u32], mut i: u32) -> u32 {
            while parent[i as usize] != i {
                parent[i as usize] = parent[parent[i as usize] as usize];
                i = parent[i as usize];
            }
            i
        }
        for &i in &candidates {
            let p = rest[i as usize];
            let c = cell(p);
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        let Some(others) = grid.get(&(c + glam::I64Vec3::new(dx, dy, dz))) else { continue };
                        for &j in others.iter().filter(|&&j| j > i) {
                            if (rest[j as usize] - p).length() <= tolerance {
                                let (a, b) = (root(&mut parent, i), root(&mut parent, j));
                                parent[a.max(b) as usize] = a.min(b);
                            }
                        }
                    }
                }
            }
        }
        let mut groups: HashMap<u32, Vec<u32>> = HashMap::new();
        for &i in &candidates {
            let r = root(&mut parent, i);
            groups.entry(r).or_default().push(i);
        }
        let mut sorted: Vec<Vec<u32>> = groups.into_values().filter(|g| g.len() > 1).collect();
        sorted.sort_unstable_by_key(|g| g[0]);
        let mut seams = Seams::default();
        for g in sorted {
            seams.starts.push(seams.members.len() as u32);
            seams.members.extend(g);
        }
        seams.starts.push(seams.members.len() as u32);
        seams.member = vec![false; stencils.len()];
        for &i in &seams.members {
            seams.member[i as usize] = true;
        }
        seams
    }

    /// True when vertex `i` belongs to a group. A welded vertex's own step is not its motion (the weld averages the
    /// members' steps, which may cancel), so the loops measure it after the weld ([`Seams::longest_motion`]).
    #[inline]
    pub fn is_member(&self, i: usize) -> bool {
        self.member.get(i).copied().unwrap_or(false)
    }

    /// The longest motion `‖after − before‖` of a group member.
    pub fn longest_motion(&self, before: &[DVec3], after: &[DVec3]) -> f64 {
        self.members.iter().map(|&i| (after[i as usize] - before[i as usize]).length()).fold(0.0, f64::max)
    }

    /// Number of groups.
    pub fn len(&self) -> usize {
        self.starts.len().saturating_sub(1)
    }

    /// True when the rest has no coincident boundary vertices.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The members of group `g`.
    pub fn group(&self, g: usize) -> &[u32] {
        &self.members[self.starts[g] as usize..self.starts[g + 1] as usize]
    }

    /// Move every group to the mean of its members' positions in `x`. A group whose members carry different mask
    /// values (or a zero mask) is left alone, so a masked-out or partly masked vertex still moves exactly as its
    /// mask says (A22); pinned boundaries never reach here (their vertices do not move).
    pub fn weld(&self, x: &mut [DVec3], mask: Option<&[f64]>) {
        for g in 0..self.len() {
            let members = self.group(g);
            if let Some(m) = mask {
                let first = m[members[0] as usize];
                if first == 0.0 || members.iter().any(|&i| m[i as usize] != first) {
                    continue;
                }
            }
            let mean = members.iter().map(|&i| x[i as usize]).sum::<DVec3>() / members.len() as f64;
            for &i in members {
                x[i as usize] = mean;
            }
        }
    }

    /// Give every member of a group the normalised sum of the members' unit normals (left alone where they cancel).
    pub fn share_normals(&self, normals: &mut [DVec3]) {
        for g in 0..self.len() {
            let members = self.group(g);
            let shared = members.iter().map(|&i| normals[i as usize]).sum::<DVec3>().normalize_or_zero();
            if shared != DVec3::ZERO {
                for &i in members {
                    normals[i as usize] = shared;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two unit quads side by side whose shared edge is duplicated (vertices 1 ≡ 4, 2 ≡ 7).
    fn split_quads() -> (Stencils, Vec<DVec3>) {
        let p = |x: f64, y: f64| DVec3::new(x, y, 0.0);
        let points = vec![p(0., 0.), p(1., 0.), p(1., 1.), p(0., 1.), p(1., 0.), p(2., 0.), p(2., 1.), p(1., 1.)];
        let stencils = Stencils::from_polygons(&[4, 4], &[0, 1, 2, 3, 4, 5, 6, 7], 8).unwrap();
        (stencils, points)
    }

    #[test]
    fn duplicated_seam_vertices_are_found_in_pairs() {
        let (stencils, points) = split_quads();
        let seams = Seams::find(&stencils, &points, 1.0);
        assert_eq!(seams.len(), 2);
        assert_eq!(seams.group(0), &[1, 4]);
        assert_eq!(seams.group(1), &[2, 7]);
    }

    #[test]
    fn vertices_apart_by_more_than_the_tolerance_are_not_welded() {
        let (stencils, mut points) = split_quads();
        points[4].x += 10.0 * SEAM_TOLERANCE;
        let seams = Seams::find(&stencils, &points, 1.0);
        assert_eq!(seams.len(), 1);
        assert_eq!(seams.group(0), &[2, 7]);
    }

    #[test]
    fn weld_moves_each_group_to_its_mean_and_respects_unequal_masks() {
        let (stencils, points) = split_quads();
        let seams = Seams::find(&stencils, &points, 1.0);
        let mut x = points.clone();
        x[1] = DVec3::new(1.0, 0.0, 1.0);
        x[4] = DVec3::new(1.0, 0.0, -1.0);
        x[2] = DVec3::new(1.0, 1.0, 2.0);
        seams.weld(&mut x, None);
        assert_eq!((x[1], x[4]), (DVec3::new(1.0, 0.0, 0.0), DVec3::new(1.0, 0.0, 0.0)));
        assert_eq!((x[2], x[7]), (DVec3::new(1.0, 1.0, 1.0), DVec3::new(1.0, 1.0, 1.0)));
        let mut y = points.clone();
        y[1].z = 1.0;
        let mut mask = vec![1.0; 8];
        mask[4] = 0.5;
        seams.weld(&mut y, Some(&mask));
        assert_eq!((y[1].z, y[4].z), (1.0, 0.0), "a group with unequal masks is left alone");
    }
}
