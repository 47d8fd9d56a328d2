#include "odestudy/mesh/vtk.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <functional>
#include <numbers>
#include <ostream>

namespace odestudy::mesh {

std::optional<VtkFormat> vtk_format_for(const std::string& path) {
  const auto dot = path.rfind('.');
  if (dot == std::string::npos || path.find('/', dot) != std::string::npos) return std::nullopt;
  std::string ext = path.substr(dot + 1);
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext == "vtu") return VtkFormat::xml;
  if (ext == "vtk") return VtkFormat::legacy;
  return std::nullopt;
}

namespace {

struct Field {
  std::string name;
  std::function<double(std::size_t)> value;
};

std::vector<Field> cell_fields(const std::vector<TetQuality>& q) {
  return {{"radius_ratio", [&q](std::size_t k) { return q[k].radius_ratio; }},
          {"min_dihedral_deg",
           [&q](std::size_t k) { return q[k].min_dihedral * 180.0 / std::numbers::pi; }},
          {"aspect", [&q](std::size_t k) { return q[k].aspect; }},
          {"volume", [&q](std::size_t k) { return q[k].volume; }}};
}

std::vector<Field> point_fields(const TetMesh& m) {
  return {{"lumped_volume", [&m](std::size_t v) { return m.lumped_volume[v]; }},
          {"in_layer", [&m](std::size_t v) { return static_cast<double>(m.vertex_in_layer[v]); }}};
}

void values(std::ostream& out, const Field& f, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) out << fmt::format("{}\n", f.value(i));
}

void write_xml(const TetMesh& m, std::ostream& out) {
  const std::vector<TetQuality> q = tet_qualities(m);
  const std::size_t np = m.vertices.size(), nc = m.tets.size();
  out << "<?xml version=\"1.0\"?>\n"
         "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" "
         "header_type=\"UInt64\">\n<UnstructuredGrid>\n"
      << fmt::format("<Piece NumberOfPoints=\"{}\" NumberOfCells=\"{}\">\n", np, nc);
  auto arrays = [&](const char* tag, const char* scalars, const std::vector<Field>& fields,
                    std::size_t n) {
    out << fmt::format("<{} Scalars=\"{}\">\n", tag, scalars);
    for (const Field& f : fields) {
      out << fmt::format("<DataArray type=\"Float64\" Name=\"{}\" format=\"ascii\">\n", f.name);
      values(out, f, n);
      out << "</DataArray>\n";
    }
    out << fmt::format("</{}>\n", tag);
  };
  arrays("PointData", "lumped_volume", point_fields(m), np);
  arrays("CellData", "radius_ratio", cell_fields(q), nc);
  out << "<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n";
  for (const auto& p : m.vertices) out << fmt::format("{} {} {}\n", p.x(), p.y(), p.z());
  out << "</DataArray>\n</Points>\n<Cells>\n"
         "<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n";
  for (const auto& t : m.tets) out << fmt::format("{} {} {} {}\n", t[0], t[1], t[2], t[3]);
  out << "</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n";
  for (std::size_t k = 1; k <= nc; ++k) out << fmt::format("{}\n", 4 * k);
  out << "</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n";
  for (std::size_t k = 0; k < nc; ++k) out << "10\n";
  out << "</DataArray>\n</Cells>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n";
}

void write_legacy(const TetMesh& m, std::ostream& out) {
  const std::vector<TetQuality> q = tet_qualities(m);
  const std::size_t np = m.vertices.size(), nc = m.tets.size();
  out << "# vtk DataFile Version 3.0\nodestudy tet mesh\nASCII\nDATASET UNSTRUCTURED_GRID\n"
      << fmt::format("POINTS {} double\n", np);
  for (const auto& p : m.vertices) out << fmt::format("{} {} {}\n", p.x(), p.y(), p.z());
  out << fmt::format("CELLS {} {}\n", nc, 5 * nc);
  for (const auto& t : m.tets) out << fmt::format("4 {} {} {} {}\n", t[0], t[1], t[2], t[3]);
  out << fmt::format("CELL_TYPES {}\n", nc);
  for (std::size_t k = 0; k < nc; ++k) out << "10\n";
  auto scalars = [&](const char* section, const std::vector<Field>& fields, std::size_t n) {
    out << fmt::format("{} {}\n", section, n);
    for (const Field& f : fields) {
      out << fmt::format("SCALARS {} double 1\nLOOKUP_TABLE default\n", f.name);
      values(out, f, n);
    }
  };
  scalars("CELL_DATA", cell_fields(q), nc);
  scalars("POINT_DATA", point_fields(m), np);
}

}  // namespace

void write_vtk(const TetMesh& m, VtkFormat format, std::ostream& out) {
  if (format == VtkFormat::xml)
    write_xml(m, out);
  else
    write_legacy(m, out);
}

}  // namespace odestudy::mesh
