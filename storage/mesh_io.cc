// The one translation unit of storage that includes VTK.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cstdint>
#include <sstream>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include <vtkCellArray.h>
#include <vtkIdList.h>
#include <vtkNew.h>
#include <vtkObject.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkSTLReader.h>
#include <vtkSTLWriter.h>
#include <vtkSmartPointer.h>
#include <vtkTriangleFilter.h>

#include "core/file_io.h"
#include "storage/cloud_io.h"
#include "storage/file_checks.h"
#include "storage/ply_mesh.h"

namespace binpick::storage {

using core::Result;
using core::Unit;

Result<core::TriangleMesh> ReadMesh(const std::filesystem::path& path) {
  using R = Result<core::TriangleMesh>;
  // VTK reports reader errors on stderr; ours are returned as values instead
  vtkObject::GlobalWarningDisplayOff();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    return R::Error("no such mesh file: " + path.string());
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  if (ext != ".stl" && ext != ".ply") {
    return R::Error("mesh file " + path.string() + " must end in .stl or .ply");
  }
  auto bytes = core::ReadBinaryFile(path);
  if (!bytes) return R::Error(bytes.error());
  const std::string_view view(reinterpret_cast<const char*>(bytes.value().data()),
                              bytes.value().size());
  if (ext == ".ply") {
    auto mesh = internal::ParsePlyMesh(view);
    if (!mesh) return R::Error("cannot parse " + path.string() + ": " + mesh.error());
    return mesh;
  }
  if (const std::string bad = internal::CheckStl(view); !bad.empty()) {
    return R::Error("cannot parse " + path.string() + ": " + bad);
  }
  vtkNew<vtkSTLReader> reader;
  reader->SetFileName(path.string().c_str());
  reader->Update();
  if (reader->GetErrorCode() != 0) return R::Error("cannot parse " + path.string() + " as STL");
  vtkSmartPointer<vtkPolyData> poly = reader->GetOutput();
  vtkNew<vtkTriangleFilter> triangles;
  triangles->SetInputData(poly);
  triangles->PassVertsOff();
  triangles->PassLinesOff();
  triangles->Update();
  vtkPolyData* out = triangles->GetOutput();
  core::TriangleMesh mesh;
  for (vtkIdType i = 0; i < out->GetNumberOfPoints(); ++i) {
    double p[3];
    out->GetPoint(i, p);
    mesh.vertices.emplace_back(p[0], p[1], p[2]);
  }
  vtkCellArray* polys = out->GetPolys();
  vtkNew<vtkIdList> ids;
  polys->InitTraversal();
  while (polys->GetNextCell(ids)) {
    if (ids->GetNumberOfIds() != 3) continue;
    mesh.faces.emplace_back(static_cast<int>(ids->GetId(0)), static_cast<int>(ids->GetId(1)),
                            static_cast<int>(ids->GetId(2)));
  }
  if (mesh.faces.empty()) return R::Error("mesh " + path.string() + " has no triangles");
  return R::Ok(std::move(mesh));
}

Result<core::TriangleMesh> ParseMesh(std::string_view format, std::span<const uint8_t> bytes) {
  using R = Result<core::TriangleMesh>;
  if (format != "stl" && format != "ply")
    return R::Error("mesh format '" + std::string(format) + "' is neither stl nor ply");
  if (format == "ply") {
    const std::string_view view(reinterpret_cast<const char*>(bytes.data()), bytes.size());
    auto mesh = internal::ParsePlyMesh(view);
    if (!mesh) return R::Error("cannot parse the PLY mesh: " + mesh.error());
    return mesh;
  }
  // VTK 9.1's STL reader reads files only: go through a private temporary file
  static std::atomic<int> counter{0};
  const std::filesystem::path tmp = std::filesystem::temp_directory_path() /
                                    ("binpick_mesh_" + std::to_string(::getpid()) + "_" +
                                     std::to_string(counter++) + "." + std::string(format));
  if (auto w = core::WriteFileAtomic(tmp, bytes); !w) return R::Error(w.error());
  auto mesh = ReadMesh(tmp);
  std::error_code ec;
  std::filesystem::remove(tmp, ec);
  return mesh;
}

Result<Unit> WriteMeshStl(const std::filesystem::path& path, const core::TriangleMesh& mesh) {
  mesh.Validate();
  vtkNew<vtkPoints> points;
  for (const Eigen::Vector3d& v : mesh.vertices) points->InsertNextPoint(v.data());
  vtkNew<vtkCellArray> polys;
  for (const Eigen::Vector3i& f : mesh.faces) {
    const vtkIdType ids[3] = {f[0], f[1], f[2]};
    polys->InsertNextCell(3, ids);
  }
  vtkNew<vtkPolyData> poly;
  poly->SetPoints(points);
  poly->SetPolys(polys);
  vtkNew<vtkSTLWriter> writer;
  writer->SetFileName(path.string().c_str());
  writer->SetInputData(poly);
  writer->SetFileTypeToBinary();
  if (writer->Write() != 1) return Result<Unit>::Error("cannot write " + path.string());
  return Result<Unit>::Ok({});
}

}  // namespace binpick::storage
