// The tet mesh for ParaView: an unstructured grid of tets (VTK cell type 10), as VTK's XML
// format (.vtu) or its legacy format (.vtk), ASCII. Cell fields radius_ratio, min_dihedral_deg,
// aspect and volume (tet_quality.hpp); point fields lumped_volume and in_layer (1 for points of
// the outer layer). Written by the project itself: both formats are a few lines of text, and
// VTK's own library (libvtk9-dev) would be a large dependency for them.
#pragma once

#include <iosfwd>
#include <optional>
#include <string>

#include "odestudy/mesh/tet_mesh.hpp"

namespace odestudy::mesh {

enum class VtkFormat { xml, legacy };

// .vtu -> xml, .vtk -> legacy (case-insensitive); nothing for any other name.
std::optional<VtkFormat> vtk_format_for(const std::string& path);

void write_vtk(const TetMesh& m, VtkFormat format, std::ostream& out);

}  // namespace odestudy::mesh
