//! relax_test.cpp — C++ test of the patchrelax bridge: relaxes small meshes through patchrelax::Relaxer (float
//! and double buffers) and checks the points against the Rust core's answer to 1e-6, computed by a reference
//! command with the `patchrelax core` JSON contract (crates/patchrelax-cxx/examples/reference.rs or the CLI).
//! Also checks relaxer reuse across frames, that each setting beyond the talk (acceleration, fold-free
//! steps, pass band, layout prefilter, boundary weights, the stabilisation switches) reaches the core, and that
//! errors arrive as patchrelax::Error with the core's message.
//!
//! Usage: relax_test [--perturb] WORKDIR REFERENCE_COMMAND...
//!   --perturb  nudge one result coordinate by 1e-5 before comparing: the run must then FAIL (proves the check bites).
#include <patchrelax/patchrelax.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

namespace {

int failures = 0;
int passes = 0;

void check(bool ok, const std::string& what) {
    if (!ok) {
        std::cerr << "FAIL: " << what << "\n";
        ++failures;
    } else {
        std::cout << "ok: " << what << "\n";
        ++passes;
    }
}

struct Mesh {
    std::vector<int> counts, indices;
    std::vector<float> rest, pose;
};

// An n×n grid of quads with the last row of quads split into triangles; rest is gently curved, the pose is the rest
// bent, twisted and jittered (deterministic), so relaxation moves every interior point.
Mesh make_mesh(int n) {
    Mesh m;
    const int w = n + 1;
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            int a = j * w + i, b = a + 1, c = a + w + 1, d = a + w;
            if (j == n - 1) {
                m.counts.insert(m.counts.end(), {3, 3});
                m.indices.insert(m.indices.end(), {a, b, c, a, c, d});
            } else {
                m.counts.push_back(4);
                m.indices.insert(m.indices.end(), {a, b, c, d});
            }
        }
    unsigned state = 12345u;
    auto jitter = [&] {
        state = state * 1664525u + 1013904223u;
        return (static_cast<float>(state >> 8) / 16777216.0f - 0.5f) * 0.2f;
    };
    for (int j = 0; j < w; ++j)
        for (int i = 0; i < w; ++i) {
            float x = static_cast<float>(i), y = static_cast<float>(j);
            float z = 0.3f * std::sin(0.7f * x) * std::cos(0.5f * y);
            m.rest.insert(m.rest.end(), {x, y, z});
            float angle = 0.08f * y;
            float px = std::cos(angle) * x - std::sin(angle) * z + jitter();
            float pz = std::sin(angle) * x + std::cos(angle) * z + 0.05f * x * x + jitter();
            m.pose.insert(m.pose.end(), {px, y + jitter(), pz});
        }
    return m;
}

std::string num(double v, int digits) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*g", digits, v);
    return buf;
}

template <typename T>
std::string ints(const std::vector<T>& v) {
    std::string s = "[";
    for (size_t k = 0; k < v.size(); ++k) s += (k ? "," : "") + std::to_string(v[k]);
    return s + "]";
}

std::string points(const std::vector<float>& xyz) {
    std::string s = "[";
    for (size_t k = 0; k < xyz.size(); k += 3)
        s += std::string(k ? "," : "") + "[" + num(xyz[k], 9) + "," + num(xyz[k + 1], 9) + "," + num(xyz[k + 2], 9) + "]";
    return s + "]";
}

const char* boolean(bool b) { return b ? "true" : "false"; }

// The settings beyond the talk in the core's JSON names; a stabilisation switch left unset is the mode's default
// (literal: off / half-disk), which the literal case below spells out.
std::string issue12_json(const patchrelax::Settings& s) {
    static const char* weights[] = {"curled", "mirrored", "halfdisk"};
    static const char* accelerations[] = {"auto", "off", "nesterov"};
    // `auto` is the mode's default: plain iterations for the talk's method.
    const bool plain = s.literal && s.acceleration == patchrelax::Acceleration::Auto;
    std::string j = std::string(",\"acceleration\":\"") +
                    (plain ? "off" : accelerations[static_cast<int>(s.acceleration)]) + "\"" +
                    ",\"passBand\":" + num(s.pass_band, 17) + ",\"layoutPrefilter\":" +
                    std::to_string(s.layout_prefilter);
    if (s.max_face_turn != 0.0) j += ",\"maxFaceTurn\":" + num(s.max_face_turn, 17);
    const bool lit = s.literal;
    j += std::string(",\"boundaryWeights\":\"") +
         weights[static_cast<int>(s.boundary_weights.value_or(lit ? patchrelax::BoundaryWeights::HalfDisk
                                                                  : patchrelax::BoundaryWeights::Curled))] +
         "\"";
    j += std::string(",\"rotationSmoothing\":") + boolean(s.rotation_smoothing.value_or(!lit));
    j += std::string(",\"weldSeams\":") + boolean(s.weld_seams.value_or(!lit));
    j += std::string(",\"divergenceGuard\":") + boolean(s.divergence_guard.value_or(!lit));
    static const char* transfers[] = {"spokes", "offset"};
    j += std::string(",\"transfer\":\"") +
         transfers[static_cast<int>(s.transfer.value_or(lit ? patchrelax::Transfer::Offset : patchrelax::Transfer::Spokes))] +
         "\"";
    j += std::string(",\"holdRigid\":") + boolean(s.hold_rigid.value_or(!lit));
    return j;
}

std::string case_json(const Mesh& m, const patchrelax::Settings& s) {
    std::string mask = "null";
    if (!s.mask.empty()) {
        mask = "[";
        for (size_t k = 0; k < s.mask.size(); ++k) mask += (k ? "," : "") + num(s.mask[k], 17);
        mask += "]";
    }
    return "{\"faceVertexCounts\":" + ints(m.counts) + ",\"faceVertexIndices\":" + ints(m.indices) +
           ",\"rest\":" + points(m.rest) + ",\"pose\":" + points(m.pose) + ",\"settings\":{\"iterations\":" +
           std::to_string(s.iterations) + ",\"alpha\":" + num(s.alpha, 17) + ",\"surfaceBlend\":" +
           num(s.surface_blend, 17) + ",\"step\":" + num(s.step, 17) + ",\"pinBoundary\":" +
           (s.pin_boundary ? "true" : "false") + ",\"rotationMode\":\"" +
           (s.rotation_mode == patchrelax::RotationMode::Fit ? "fit" : "frames") + "\",\"mask\":" + mask +
           ",\"maskMode\":\"" + (s.mask_mode == patchrelax::MaskMode::Step ? "step" : "blend") + "\"" +
           ",\"tolerance\":" + (s.tolerance != 0.0 ? num(s.tolerance, 17) : std::string("null")) +
           (s.literal ? ",\"anchor\":\"first\",\"surfaceMode\":\"lift\"" : "") + issue12_json(s) + "}}";
}

// Every number in the output JSON {"points": [[x,y,z],...]}, in order.
std::vector<double> read_numbers(const std::string& path) {
    std::ifstream in(path);
    std::stringstream buf;
    buf << in.rdbuf();
    std::string text = buf.str();
    size_t at = text.find("\"points\"");
    std::vector<double> out;
    if (at == std::string::npos) return out;
    for (size_t k = at + 8; k < text.size(); ++k)
        if (text[k] == '[' || text[k] == ']' || text[k] == ',' || text[k] == ':' || text[k] == '}' ||
            std::isspace(static_cast<unsigned char>(text[k])))
            text[k] = ' ';
    std::istringstream nums(text.substr(at + 8));
    double v;
    while (nums >> v) out.push_back(v);
    return out;
}

template <typename T>
double max_diff(const std::vector<T>& got, const std::vector<double>& want) {
    if (got.size() != want.size()) return INFINITY;
    double d = 0.0;
    for (size_t k = 0; k < got.size(); ++k) d = std::fmax(d, std::fabs(static_cast<double>(got[k]) - want[k]));
    return d;
}

template <typename F>
std::string error_of(F&& f) {
    try {
        f();
    } catch (const patchrelax::Error& e) {
        return e.what();
    } catch (const std::exception& e) {
        return std::string("wrong exception type: ") + e.what();
    }
    return "no exception";
}

}  // namespace

int main(int argc, char** argv) {
    int arg = 1;
    bool perturb = false;
    if (arg < argc && std::string(argv[arg]) == "--perturb") {
        perturb = true;
        ++arg;
    }
    if (argc - arg < 2) {
        std::cerr << "usage: relax_test [--perturb] WORKDIR REFERENCE_COMMAND...\n";
        return 2;
    }
    const std::string dir = argv[arg++];
    std::string reference;
    for (; arg < argc; ++arg) reference += std::string("'") + argv[arg] + "' ";

    const Mesh mesh = make_mesh(6);
    const size_t n = mesh.rest.size() / 3;
    patchrelax::Relaxer relaxer(mesh.counts, mesh.indices, mesh.rest);
    check(relaxer.pointCount() == n, "pointCount() is the topology's point count");

    patchrelax::Settings defaults;
    patchrelax::Settings fit;
    fit.rotation_mode = patchrelax::RotationMode::Fit;
    fit.iterations = 12;
    fit.alpha = 0.7;
    fit.surface_blend = 0.3;
    fit.step = 0.8;
    fit.pin_boundary = true;
    for (size_t v = 0; v < n; ++v) fit.mask.push_back(v % 5 == 0 ? 0.0 : 0.25 + 0.75 * static_cast<double>(v % 3) / 2);
    // The mask's other meaning: it scales each step (the default blends the result).
    patchrelax::Settings step_mask = fit;
    step_mask.mask_mode = patchrelax::MaskMode::Step;
    patchrelax::Settings literal;
    literal.literal = true;
    literal.surface_blend = 0.5;
    // The options beyond the talk: faster convergence and fold-free steps on the pose, every stabilisation switch set
    // against its default; shape-preserving smoothing (alpha 0) with a prefiltered layout; the literal method with
    // one stabilisation fix named on top of it.
    patchrelax::Settings fold_free;
    fold_free.acceleration = patchrelax::Acceleration::Nesterov;
    fold_free.max_face_turn = 45.0;
    fold_free.boundary_weights = patchrelax::BoundaryWeights::Mirrored;
    fold_free.rotation_smoothing = false;
    fold_free.weld_seams = false;
    fold_free.divergence_guard = false;
    patchrelax::Settings shape;
    shape.alpha = 0.0;
    shape.pass_band = 0.1;
    shape.layout_prefilter = 3;
    patchrelax::Settings literal_curled = literal;
    literal_curled.boundary_weights = patchrelax::BoundaryWeights::Curled;
    literal_curled.rotation_smoothing = true;
    // Frames → fit → frames → literal → …: the relaxer rebuilds its rest precompute whenever the settings it
    // depends on change (rotation mode, literal, boundary weights, layout prefilter).
    const std::vector<std::pair<std::string, patchrelax::Settings>> cases = {
        {"defaults", defaults},       {"fit+mask+pin", fit},         {"fit+step mask+pin", step_mask},
        {"defaults again", defaults},
        {"literal", literal},         {"nesterov+fold-free+switches", fold_free},
        {"pass band+prefilter", shape}, {"literal+curled+rotation smoothing", literal_curled},
        {"defaults after all", defaults}};

    for (size_t c = 0; c < cases.size(); ++c) {
        const auto& [name, settings] = cases[c];
        const std::string in = dir + "/case" + std::to_string(c) + ".json";
        const std::string out = dir + "/expected" + std::to_string(c) + ".json";
        std::ofstream(in) << case_json(mesh, settings);
        const std::string cmd = reference + "'" + in + "' -o '" + out + "'";
        if (std::system(cmd.c_str()) != 0) {
            check(false, name + ": reference command failed: " + cmd);
            continue;
        }
        const std::vector<double> want = read_numbers(out);
        check(want.size() == 3 * n, name + ": reference has one point per mesh point");

        std::vector<float> f32 = mesh.pose;
        patchrelax::Stats stats = relaxer.relax(f32, settings);
        if (perturb) f32[3 * (n / 2) + 1] += 1e-5f;
        check(stats.iterations == settings.iterations || (settings.tolerance != 0.0 && stats.converged),
              name + ": ran every iteration (or met the tolerance)");
        check(max_diff(f32, want) <= 1e-6, name + ": float result equals the core's (max diff " +
                                                num(max_diff(f32, want), 3) + ")");
        check(max_diff(mesh.pose, want) > 1e-3, name + ": relaxation moved the points");

        std::vector<double> f64(mesh.pose.begin(), mesh.pose.end());
        relaxer.relax(f64, settings);
        check(max_diff(f64, want) <= 1e-6, name + ": double result equals the core's (max diff " +
                                                num(max_diff(f64, want), 3) + ")");

        std::vector<float> raw = mesh.pose;
        relaxer.relax(raw.data(), n, settings);
        check(max_diff(raw, want) <= 1e-6 || perturb, name + ": pointer+count overload equals the core's");
    }

    // Each option beyond the talk on its own changes the result against its baseline, so none is dropped on its way to
    // the core (the cases above check the combined settings against the reference). weld_seams and
    // divergence_guard cannot show on this grid (no unwelded seams, no divergence): the Rust bridge test covers them.
    patchrelax::Settings smoothing;
    smoothing.alpha = 0.0;
    std::vector<std::tuple<std::string, patchrelax::Settings, patchrelax::Settings>> singles;
    auto single = [&](const std::string& what, const patchrelax::Settings& base, auto set) {
        patchrelax::Settings s = base;
        set(s);
        singles.emplace_back(what, base, s);
    };
    single("acceleration", defaults, [](auto& s) { s.acceleration = patchrelax::Acceleration::Off; });
    single("transfer", defaults, [](auto& s) { s.transfer = patchrelax::Transfer::Offset; });
    single("max_face_turn", defaults, [](auto& s) { s.max_face_turn = 2.0; });
    single("boundary_weights", defaults, [](auto& s) { s.boundary_weights = patchrelax::BoundaryWeights::HalfDisk; });
    single("rotation_smoothing", defaults, [](auto& s) { s.rotation_smoothing = false; });
    single("pass_band", smoothing, [](auto& s) { s.pass_band = 0.1; });
    single("layout_prefilter", smoothing, [](auto& s) { s.layout_prefilter = 3; });
    single("boundary_weights over literal", literal,
           [](auto& s) { s.boundary_weights = patchrelax::BoundaryWeights::Mirrored; });
    for (const auto& [what, base, set] : singles) {
        std::vector<double> a(mesh.pose.begin(), mesh.pose.end()), b = a;
        relaxer.relax(a, base);
        relaxer.relax(b, set);
        check(max_diff(a, b) > 1e-4, what + " reaches the core (changes the result by " + num(max_diff(a, b), 3) + ")");
    }

    // Errors: the core's one-line reason as patchrelax::Error.
    std::vector<float> two(6, 0.0f);
    check(error_of([&] { relaxer.relax(two, defaults); }) ==
              "pose has 2 points but the topology has " + std::to_string(n),
          "wrong point count throws the core's message");
    std::vector<float> ragged(7, 0.0f);
    check(error_of([&] { relaxer.relax(ragged, defaults); }).find("multiple of 3") != std::string::npos,
          "a buffer that is not xyz triples throws");
    patchrelax::Settings bad_step;
    bad_step.step = 0.0;
    std::vector<float> pose = mesh.pose;
    check(error_of([&] { relaxer.relax(pose, bad_step); }) == "setting step = 0 is invalid: must lie in (0, 0.9]",
          "bad step throws the core's message");
    check(pose == mesh.pose, "a refused relax leaves the points untouched");
    patchrelax::Settings short_mask;
    short_mask.mask = {1.0, 1.0};
    check(error_of([&] { relaxer.relax(pose, short_mask); }) ==
              "mask has 2 points but the topology has " + std::to_string(n),
          "short mask throws the core's message");
    patchrelax::Settings bad_turn;
    bad_turn.max_face_turn = -10.0;
    check(error_of([&] { relaxer.relax(pose, bad_turn); }) ==
              "setting maxFaceTurn = -10 is invalid: must lie in (0, 180] degrees",
          "negative max_face_turn throws the core's message");
    patchrelax::Settings bad_band;
    bad_band.pass_band = 1.0;
    check(error_of([&] { relaxer.relax(pose, bad_band); }) == "setting passBand = 1 is invalid: must lie in [0, 0.1]",
          "pass_band 1 throws the core's message");
    check(error_of([&] { patchrelax::Relaxer bad({4}, {0, 1, 2}, mesh.rest); }) ==
              "faceVertexCounts sum to 4 but faceVertexIndices has 3 entries",
          "bad topology throws the core's message from the constructor");

    std::cout << (failures ? "FAILED" : "all passed") << "\n";
    std::cout << "relax_test: " << passes << " passed, " << failures << " failed\n";
    return failures ? 1 : 0;
}
