// fileFormat.cpp — the patchrelax USD file-format plugin: a recipe file (`NAME.patchrelax`, JSON naming the input
// stage, optional prims, rest and settings; crates/patchrelax-usd/src/recipe.rs) opens as the layer of relaxed overs
// (points, extent, normals per time sample, the input's layer metadata) that `patchrelax relax` writes for the same
// job. The relaxation runs in Rust (patchrelax_usd, through the cxx bridge in crates/patchrelax-cxx/src/recipe.rs),
// which returns the layer as usda text; USD's own usda reader fills the layer from it. Writing (export, usdcat)
// delegates to usda as well. A recipe that cannot be run posts a TF_RUNTIME_ERROR naming the recipe and the reason,
// leaves the layer empty and fails the read: the host keeps running and composes the rest of its stage.
#include "fileFormat.h"

#include "patchrelax-cxx/src/recipe.rs.h"

#include <exception>
#include <ostream>
#include <string>

PATCHRELAX_PXR_OPEN_SCOPE

namespace {
const TfToken& formatId() {
    static const TfToken id("patchrelax");
    return id;
}

SdfFileFormatConstPtr usda() { return SdfFileFormat::FindByExtension("usda"); }
}  // namespace

TF_REGISTRY_FUNCTION(TfType) { SDF_DEFINE_FILE_FORMAT(PatchRelaxFileFormat, SdfFileFormat); }

PatchRelaxFileFormat::PatchRelaxFileFormat()
    : SdfFileFormat(formatId(), TfToken("1"), TfToken("usd"), formatId().GetString()) {}

PatchRelaxFileFormat::~PatchRelaxFileFormat() = default;

bool PatchRelaxFileFormat::CanRead(const std::string&) const {
    // Any file with the extension: a recipe that does not parse is reported by Read, naming the reason.
    return true;
}

bool PatchRelaxFileFormat::Read(SdfLayer* layer, const std::string& resolvedPath, bool) const {
    std::string usdaText;
    std::string failure;
    try {
        rust::String text = patchrelax::ffi::relax_recipe(rust::Str(resolvedPath));
        usdaText.assign(text.data(), text.size());
    } catch (const std::exception& e) {
        failure = e.what();
    } catch (...) {
        failure = "unknown error";
    }
    const SdfFileFormatConstPtr text = usda();
    if (failure.empty() && !text) {
        failure = "USD has no usda file format";
    }
    if (failure.empty() && !text->ReadFromString(layer, usdaText)) {
        failure = "USD could not parse the relaxed layer (usda errors above)";
    }
    if (failure.empty()) {
        return true;
    }
    TF_RUNTIME_ERROR("patchrelax: cannot relax recipe @%s@: %s", resolvedPath.c_str(), failure.c_str());
    // Nothing of a failed recipe stays in the layer, and the read fails: SdfLayer::FindOrOpen returns null with
    // this error, and a stage composing the recipe gets a composition error carrying it ("Could not load sublayer
    // @…@ -- patchrelax: cannot relax recipe …") and composes everything else. (Returning an empty layer as a
    // success was tried: Pcp then drops the error, so the host would show unrelaxed points without saying why.)
    SdfAbstractDataRefPtr empty = InitData(layer->GetFileFormatArguments());
    _SetLayerData(layer, empty);
    return false;
}

bool PatchRelaxFileFormat::WriteToString(const SdfLayer& layer, std::string* str, const std::string& comment) const {
    const SdfFileFormatConstPtr text = usda();
    return text && text->WriteToString(layer, str, comment);
}

bool PatchRelaxFileFormat::WriteToStream(const SdfSpecHandle& spec, std::ostream& out, size_t indent) const {
    const SdfFileFormatConstPtr text = usda();
    return text && text->WriteToStream(spec, out, indent);
}

PATCHRELAX_PXR_CLOSE_SCOPE
