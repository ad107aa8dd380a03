// pxrCompat.h — the few Pixar USD headers the patchrelax file-format plugin uses, from either layout:
// the PyPI split packages (pxr-sdf-dev, pxr-tf-dev, …: <pxr/sdf/…>, <pxr/tf/…>, SDF_NAMESPACE_OPEN_SCOPE) or an
// upstream OpenUSD install (<pxr/usd/sdf/…>, <pxr/base/tf/…>, PXR_NAMESPACE_OPEN_SCOPE). Both put the code in the
// same versioned namespace (pxrInternal_v0_YY_MM__pxrReserved__ by default).
#pragma once

#if __has_include(<pxr/sdf/fileFormat.h>)
#include <pxr/sdf/fileFormat.h>
#include <pxr/sdf/layer.h>
#include <pxr/tf/diagnostic.h>
#include <pxr/tf/registryManager.h>
#include <pxr/tf/token.h>
#include <pxr/tf/type.h>
#define PATCHRELAX_PXR_OPEN_SCOPE SDF_NAMESPACE_OPEN_SCOPE
#define PATCHRELAX_PXR_CLOSE_SCOPE SDF_NAMESPACE_CLOSE_SCOPE
#elif __has_include(<pxr/usd/sdf/fileFormat.h>)
#include <pxr/pxr.h>
#include <pxr/usd/sdf/fileFormat.h>
#include <pxr/usd/sdf/layer.h>
#include <pxr/base/tf/diagnostic.h>
#include <pxr/base/tf/registryManager.h>
#include <pxr/base/tf/token.h>
#include <pxr/base/tf/type.h>
#define PATCHRELAX_PXR_OPEN_SCOPE PXR_NAMESPACE_OPEN_SCOPE
#define PATCHRELAX_PXR_CLOSE_SCOPE PXR_NAMESPACE_CLOSE_SCOPE
#else
#error "patchrelax usd_plugin: no Pixar USD headers found (pxr/sdf/fileFormat.h or pxr/usd/sdf/fileFormat.h)"
#endif
