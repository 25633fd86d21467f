#include "core/target_surface.h"

#include <vtkCellArray.h>
#include <vtkGenericCell.h>
#include <vtkNew.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkSmartPointer.h>
#include <vtkStaticCellLocator.h>

#include "core/error.h"

namespace binpick::core {

namespace {
// scratch cell for the locator's queries: one per thread, so queries from several threads
// never share it, and none pays for creating a VTK object per query
vtkGenericCell* ScratchCell() {
  thread_local vtkSmartPointer<vtkGenericCell> cell = vtkSmartPointer<vtkGenericCell>::New();
  return cell;
}
}  // namespace

struct TargetSurface::Impl {
  vtkSmartPointer<vtkPolyData> poly;
  vtkSmartPointer<vtkStaticCellLocator> locator;
};

TargetSurface::TargetSurface(const TriangleMesh& mesh_O) {
  mesh_O.Validate();
  bounds_ = mesh_O.Bounds();
  auto impl = std::make_shared<Impl>();
  vtkNew<vtkPoints> points;
  points->SetDataTypeToDouble();
  points->SetNumberOfPoints(static_cast<vtkIdType>(mesh_O.vertices.size()));
  for (std::size_t i = 0; i < mesh_O.vertices.size(); ++i) {
    points->SetPoint(static_cast<vtkIdType>(i), mesh_O.vertices[i].data());
  }
  vtkNew<vtkCellArray> polys;
  for (const Eigen::Vector3i& f : mesh_O.faces) {
    const vtkIdType ids[3] = {f[0], f[1], f[2]};
    polys->InsertNextCell(3, ids);
  }
  impl->poly = vtkSmartPointer<vtkPolyData>::New();
  impl->poly->SetPoints(points);
  impl->poly->SetPolys(polys);
  impl->locator = vtkSmartPointer<vtkStaticCellLocator>::New();
  impl->locator->SetDataSet(impl->poly);
  impl->locator->BuildLocator();
  // build the polydata's cell links now: queries from several threads must not race to do it
  impl->poly->BuildCells();
  impl_ = std::move(impl);
}

double TargetSurface::Distance(const Eigen::Vector3d& p_O) const {
  double closest[3];
  vtkIdType cell_id = -1;
  int sub_id = 0;
  double dist2 = 0;
  impl_->locator->FindClosestPoint(p_O.data(), closest, ScratchCell(), cell_id, sub_id, dist2);
  return std::sqrt(dist2);
}

bool TargetSurface::IsWithin(const Eigen::Vector3d& p_O, double radius) const {
  if (!bounds_.Inflated(radius).Contains(p_O)) return false;
  double x[3] = {p_O.x(), p_O.y(), p_O.z()};
  double closest[3];
  vtkIdType cell_id = -1;
  int sub_id = 0;
  double dist2 = 0;
  int inside = 0;
  const vtkIdType found = impl_->locator->FindClosestPointWithinRadius(
      x, radius, closest, ScratchCell(), cell_id, sub_id, dist2, inside);
  return found != 0 && dist2 <= radius * radius;
}

}  // namespace binpick::core
