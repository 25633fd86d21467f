#pragma once
/// @file
/// A part's collision pieces over its mesh, for `binpick part new` and `part check`: the mesh
/// translucent, each piece opaque in its own colour, seen from the front and from above.

#include "core/part_model.h"
#include "core/result.h"
#include "render/image.h"

namespace binpick::app {

/// Renders the part off-screen, two views side by side, each `view_width` × `view_height`
/// pixels. An error value when no headless OpenGL context can be made.
core::Result<render::Image> PartPicture(const core::PartModel& part, int view_width = 480,
                                        int view_height = 400);

}  // namespace binpick::app
