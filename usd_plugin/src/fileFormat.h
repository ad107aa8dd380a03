// fileFormat.h — PatchRelaxFileFormat: USD reads a `NAME.patchrelax` recipe as the layer `patchrelax relax` would
// write for it (the relaxed overs), computed in memory by the Rust USD processor; see fileFormat.cpp.
#pragma once

#include "pxrCompat.h"

PATCHRELAX_PXR_OPEN_SCOPE

class PatchRelaxFileFormat : public SdfFileFormat {
public:
    bool CanRead(const std::string& file) const override;
    bool Read(SdfLayer* layer, const std::string& resolvedPath, bool metadataOnly) const override;
    bool WriteToString(const SdfLayer& layer, std::string* str, const std::string& comment) const override;
    bool WriteToStream(const SdfSpecHandle& spec, std::ostream& out, size_t indent) const override;

protected:
    SDF_FILE_FORMAT_FACTORY_ACCESS;
    PatchRelaxFileFormat();
    ~PatchRelaxFileFormat() override;
};

PATCHRELAX_PXR_CLOSE_SCOPE
