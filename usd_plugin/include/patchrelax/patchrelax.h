//! patchrelax.h — the C++ API of patchrelax (Pixar's "Patch-based Surface Relaxation"), a thin layer over the
//! Rust core through the cxx bridge in crates/patchrelax-cxx. Link libpatchrelax_cxx.a (pkg-config: patchrelax).
//!
//!     patchrelax::Relaxer relaxer(faceVertexCounts, faceVertexIndices, restPoints);  // once per mesh
//!     patchrelax::Settings settings;                                                  // production defaults
//!     relaxer.relax(points, settings);                                                // per frame, in place
//!
//! Points are flat xyz triples (std::vector<float|double> or pointer + point count). Errors throw
//! patchrelax::Error (a std::runtime_error) whose what() is the core's one-line reason.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "patchrelax-cxx/src/lib.rs.h"
#include "rust/cxx.h"

namespace patchrelax {

/// Why the core refused its input (bad topology, wrong point count, non-finite points, bad setting or mask).
class Error : public std::runtime_error {
public:
    explicit Error(const std::string& what) : std::runtime_error(what) {}
};

/// Rotation estimate R_i (docs/method.md §5).
enum class RotationMode : std::uint8_t {
    Frames = 0,  ///< R_i = F_i F̂_iᵀ from orthonormal frames (default).
    Fit = 1,     ///< Best-fit rotation of the pose spokes onto the rest spokes.
};

/// Acceleration of the Jacobi iterations.
enum class Acceleration : std::uint8_t {
    Auto = 0,      ///< Nesterov when alpha > 0 (the iteration has a limit), plain at alpha 0 and with literal (default).
    Off = 1,       ///< Plain iterations.
    Nesterov = 2,  ///< Momentum with restart: fewer iterations to the same limit.
};

/// How the rest layout is carried onto the pose (docs/method.md §15).
enum class Transfer : std::uint8_t {
    Spokes = 0,  ///< Each rest spoke by the mean rotation of its two ends: bent joints keep their edge lengths (default).
    Offset = 1,  ///< The whole rest offset by one rotation, R v-hat (the talk's; literal).
};

/// What a mask value means.
enum class MaskMode : std::uint8_t {
    Blend = 0,  ///< That fraction of the effect: output = input + m (relaxed - input); mask 0 stays (default).
    Step = 1,   ///< The mask scales each iteration's step (a fractional value mostly slows the iteration).
};

/// Weights of boundary stars (docs/method.md §4, §13.2).
enum class BoundaryWeights : std::uint8_t {
    Curled = 0,    ///< Mirrored chart where the boundary curls, half-disk elsewhere (default).
    Mirrored = 1,  ///< The half-disk chart mirrored across the boundary everywhere.
    HalfDisk = 2,  ///< The talk's half-disk chart (literal).
};

/// The spoke that defines each vertex frame's tangent (docs/method.md §5, §13).
enum class Anchor : std::uint8_t {
    Tangential = 0,  ///< The first spoke whose tangential fraction is near the largest (default).
    First = 1,       ///< The first spoke (the talk's; literal).
};

/// How the surface-constrained target of surface_blend is formed (docs/method.md §7).
enum class SurfaceMode : std::uint8_t {
    Tangent = 0,  ///< The 3D step within the input's tangent plane: cannot shrink the surface (default).
    Lift = 1,     ///< The displacement lifted onto the star's wedge triangles (the talk's; literal).
};

/// Settings of one relaxation; the defaults are the core's production defaults (Settings::default()). The names
/// are the core's settings table's (crates/patchrelax/src/settings/table.rs: the CLI's flags, the recipe keys and the
/// PatchRelaxAPI attributes in snake_case); 0 is off wherever a setting can be off. Enumerator values are the
/// positions of the names in the core's tables (patchrelax::Named); a test checks this header against them.
struct Settings {
    std::uint32_t iterations = 200;  ///< Jacobi iterations K: the cap when a tolerance is set.
    double alpha = 1.0;             ///< 0 = span-aware smoothing, 1 = transfer the rest layout.
    double surface_blend = 0.0;     ///< β in [0, 1]: share of the surface-constrained update.
    double step = 0.5;              ///< τ in (0, 0.9] (at 1 the iteration diverges).
    bool pin_boundary = false;      ///< Keep boundary vertices in place.
    RotationMode rotation_mode = RotationMode::Frames;
    double tolerance = 0.001;       ///< Early stop (in mean edge lengths), >= 0; 0 = off (run all iterations).
    std::vector<double> mask;       ///< Per-vertex fraction of the effect in [0, 1] (mask_mode); empty = no mask.
    MaskMode mask_mode = MaskMode::Blend;
    bool literal = false;           ///< The talk's method exactly (no stability fixes); for reference only.
    // --- beyond the talk ---
    Acceleration acceleration = Acceleration::Auto;
    double max_face_turn = 0.0;     ///< Fold-free steps: no face turns more than this (degrees, (0, 180]); 0 = off.
    double pass_band = 0.0;         ///< Shape-preserving smoothing (alpha 0): Taubin's pass-band in [0, 0.1]; 0 = off.
    std::uint32_t layout_prefilter = 0;  ///< Taubin pairs applied to the rest before its weights; 0 = off.
    // Stabilisation fixes: unset = the mode's default (on / curled; off / half-disk with `literal`).
    std::optional<BoundaryWeights> boundary_weights;
    std::optional<bool> rotation_smoothing;  ///< Carry the rest offset with the neighbours' mean rotation.
    std::optional<bool> weld_seams;          ///< Coincident rest boundary vertices (unwelded seams) move as one.
    std::optional<bool> divergence_guard;    ///< Stop a diverging run at its last good iterate (Stats::diverged).
    // Rigging mode: unset = the mode's default (spokes / on; offset / off with `literal`).
    std::optional<Transfer> transfer;        ///< How the rest layout is carried onto the pose.
    std::optional<bool> hold_rigid;          ///< Hold the parts of the pose that are a rigid motion of the rest.
    // The talk's frames and surface target: unset = the mode's default (tangential / tangent; first / lift).
    std::optional<Anchor> anchor;            ///< The spoke that defines each frame's tangent.
    std::optional<SurfaceMode> surface_mode; ///< How the surface-constrained target is formed.
};

/// What one relaxation did.
struct Stats {
    std::uint32_t iterations = 0;     ///< Iterations run.
    double last_step = 0.0;           ///< Longest step of the last iteration, in mean rest edge lengths.
    bool converged = false;           ///< The tolerance stopped the loop.
    std::size_t frozen_vertices = 0;  ///< Vertices that never move.
    std::uint64_t skipped_updates = 0;
    /// True when the divergence guard stopped the run (the points are its last iterate before the growth).
    bool diverged = false;
};

/// Topology + rest pose, precomputed once; relax() any number of poses (frames) of the same mesh. The rest
/// precompute is rebuilt only when the settings it depends on change (rotation_mode, literal, boundary_weights,
/// layout_prefilter, anchor). Not thread-safe: one Relaxer per thread.
class Relaxer {
public:
    Relaxer(const std::vector<int>& face_vertex_counts, const std::vector<int>& face_vertex_indices,
            const std::vector<float>& rest_xyz)
        : inner_(guard([&] {
              return ffi::new_relaxer_f32(slice(face_vertex_counts), slice(face_vertex_indices),
                                          rust::Slice<const float>(rest_xyz.data(), rest_xyz.size()));
          })) {}

    Relaxer(const std::vector<int>& face_vertex_counts, const std::vector<int>& face_vertex_indices,
            const std::vector<double>& rest_xyz)
        : inner_(guard([&] {
              return ffi::new_relaxer_f64(slice(face_vertex_counts), slice(face_vertex_indices),
                                          rust::Slice<const double>(rest_xyz.data(), rest_xyz.size()));
          })) {}

    /// Number of mesh points (the topology's).
    std::size_t pointCount() const { return inner_->point_count(); }

    /// Relax `point_count` xyz triples at `xyz` in place.
    Stats relax(float* xyz, std::size_t point_count, const Settings& settings = Settings()) {
        return guard([&] {
            return convert(inner_->relax_f32(rust::Slice<float>(xyz, 3 * point_count), ffi_settings(settings),
                                             mask(settings)));
        });
    }
    Stats relax(double* xyz, std::size_t point_count, const Settings& settings = Settings()) {
        return guard([&] {
            return convert(inner_->relax_f64(rust::Slice<double>(xyz, 3 * point_count), ffi_settings(settings),
                                             mask(settings)));
        });
    }
    /// Relax a flat xyz buffer in place (size must be a multiple of 3).
    Stats relax(std::vector<float>& xyz, const Settings& settings = Settings()) {
        return guard([&] {
            return convert(inner_->relax_f32(rust::Slice<float>(xyz.data(), xyz.size()), ffi_settings(settings),
                                             mask(settings)));
        });
    }
    Stats relax(std::vector<double>& xyz, const Settings& settings = Settings()) {
        return guard([&] {
            return convert(inner_->relax_f64(rust::Slice<double>(xyz.data(), xyz.size()), ffi_settings(settings),
                                             mask(settings)));
        });
    }

private:
    template <typename F>
    static auto guard(F&& f) -> decltype(f()) {
        try {
            return f();
        } catch (const rust::Error& e) {
            throw Error(e.what());
        }
    }
    static rust::Slice<const std::int32_t> slice(const std::vector<int>& v) {
        static_assert(sizeof(int) == sizeof(std::int32_t), "int must be 32-bit");
        return rust::Slice<const std::int32_t>(reinterpret_cast<const std::int32_t*>(v.data()), v.size());
    }
    static rust::Slice<const double> mask(const Settings& s) {
        return rust::Slice<const double>(s.mask.data(), s.mask.size());
    }
    /// The bridge's code for "unset: the mode's default" (MODE_DEFAULT in crates/patchrelax-cxx/src/lib.rs).
    static constexpr std::uint8_t kModeDefault = 255;
    static std::uint8_t optional_bool(const std::optional<bool>& b) {
        return b ? static_cast<std::uint8_t>(*b) : kModeDefault;
    }
    static ffi::FfiSettings ffi_settings(const Settings& s) {
        ffi::FfiSettings f;
        f.iterations = s.iterations;
        f.alpha = s.alpha;
        f.surface_blend = s.surface_blend;
        f.step = s.step;
        f.pin_boundary = s.pin_boundary;
        f.rotation_mode = static_cast<std::uint8_t>(s.rotation_mode);
        f.tolerance = s.tolerance;
        f.literal = s.literal;
        f.acceleration = static_cast<std::uint8_t>(s.acceleration);
        f.mask_mode = static_cast<std::uint8_t>(s.mask_mode);
        f.max_face_turn = s.max_face_turn;
        f.pass_band = s.pass_band;
        f.layout_prefilter = s.layout_prefilter;
        f.boundary_weights = s.boundary_weights ? static_cast<std::uint8_t>(*s.boundary_weights) : kModeDefault;
        f.rotation_smoothing = optional_bool(s.rotation_smoothing);
        f.weld_seams = optional_bool(s.weld_seams);
        f.divergence_guard = optional_bool(s.divergence_guard);
        f.transfer = s.transfer ? static_cast<std::uint8_t>(*s.transfer) : kModeDefault;
        f.hold_rigid = optional_bool(s.hold_rigid);
        f.anchor = s.anchor ? static_cast<std::uint8_t>(*s.anchor) : kModeDefault;
        f.surface_mode = s.surface_mode ? static_cast<std::uint8_t>(*s.surface_mode) : kModeDefault;
        return f;
    }
    static Stats convert(const ffi::FfiStats& f) {
        Stats s;
        s.iterations = f.iterations;
        s.last_step = f.last_step;
        s.converged = f.converged;
        s.frozen_vertices = f.frozen_vertices;
        s.skipped_updates = f.skipped_updates;
        s.diverged = f.diverged;
        return s;
    }

    rust::Box<ffi::RustRelaxer> inner_;
};

}  // namespace patchrelax
