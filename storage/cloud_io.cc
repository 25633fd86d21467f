// The one translation unit of storage that includes PCL.
#include "storage/cloud_io.h"
#include "core/file_io.h"
#include "storage/file_checks.h"

#include <algorithm>
#include <cctype>
#include <system_error>

#include <pcl/common/io.h>
#include <pcl/console/print.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

namespace binpick::storage {

using core::Result;
using core::Unit;

namespace {

std::string LowerExtension(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return ext;
}

void QuietPcl() {
  // PCL reports errors on stderr; ours are returned as values instead
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
}

// what `check` says of the file's bytes; a file that cannot be read passes (PCL says so)
std::string CheckedBytes(const std::filesystem::path& path,
                         std::string (*check)(std::string_view)) {
  auto bytes = core::ReadBinaryFile(path);
  if (!bytes) return "";
  return check(
      std::string_view(reinterpret_cast<const char*>(bytes.value().data()), bytes.value().size()));
}

}  // namespace

namespace {

// ReadCloud, but an exception PCL throws passes through
Result<std::vector<Eigen::Vector3f>> ReadCloudOrThrow(const std::filesystem::path& path) {
  using R = Result<std::vector<Eigen::Vector3f>>;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    return R::Error("no such cloud file: " + path.string());
  QuietPcl();
  const std::string ext = LowerExtension(path);
  pcl::PCLPointCloud2 blob;
  int status = -1;
  if (ext == ".pcd") {
    pcl::PCDReader reader;
    // PCL 1.13.0 crashes reading a PCD whose header declares no fields (PCL issue #5854, fixed
    // after 1.13.1): read the header alone first and refuse such files ourselves
    pcl::PCLPointCloud2 header;
    Eigen::Vector4f origin;
    Eigen::Quaternionf orientation;
    int version = 0;
    int data_type = 0;
    unsigned int data_index = 0;
    if (const std::string bad = CheckedBytes(path, internal::CheckPcd); !bad.empty())
      return R::Error("cannot parse " + path.string() + ": " + bad);
    if (reader.readHeader(path.string(), header, origin, orientation, version, data_type,
                          data_index) < 0 ||
        header.fields.empty()) {
      return R::Error("cannot parse " + path.string() + " as a PCD cloud (no valid header)");
    }
    status = reader.read(path.string(), blob);
  } else if (ext == ".ply") {
    if (const std::string bad = CheckedBytes(path, internal::CheckPly); !bad.empty())
      return R::Error("cannot parse " + path.string() + ": " + bad);
    pcl::PLYReader reader;
    status = reader.read(path.string(), blob);
  } else {
    return R::Error("cloud file " + path.string() + " must end in .pcd or .ply");
  }
  if (status < 0)
    return R::Error("cannot parse " + path.string() + " as a " + ext.substr(1) + " cloud");
  const auto has = [&blob](const char* name) {
    return std::any_of(blob.fields.begin(), blob.fields.end(),
                       [name](const pcl::PCLPointField& f) { return f.name == name; });
  };
  if (!has("x") || !has("y") || !has("z")) {
    return R::Error("cloud " + path.string() + " has no x, y, z fields");
  }
  // what PCL's conversion trusts without checking: it takes the first point of an empty cloud
  // and copies width × height points of point_step bytes from the data (found by fuzzing:
  // tests/storage/cloud_io_test.cc, NoPointsAndTruncatedDataAreErrorsNotCrashes)
  const uint64_t points_declared = static_cast<uint64_t>(blob.width) * blob.height;
  if (points_declared == 0) return R::Ok({});
  for (const pcl::PCLPointField& f : blob.fields) {
    const uint64_t end = f.offset + static_cast<uint64_t>(pcl::getFieldSize(f.datatype)) *
                                        std::max<uint32_t>(f.count, 1);
    if (pcl::getFieldSize(f.datatype) == 0 || end > blob.point_step) {
      return R::Error("cloud " + path.string() + ": field " + f.name +
                      " lies outside its point of " + std::to_string(blob.point_step) + " bytes");
    }
  }
  if (blob.point_step == 0 || blob.row_step < static_cast<uint64_t>(blob.width) * blob.point_step ||
      blob.data.size() < static_cast<uint64_t>(blob.row_step) * blob.height) {
    return R::Error("cloud " + path.string() + " declares " + std::to_string(points_declared) +
                    " points but holds " + std::to_string(blob.data.size()) + " bytes of them");
  }
  pcl::PointCloud<pcl::PointXYZ> cloud;
  pcl::fromPCLPointCloud2(blob, cloud);
  std::vector<Eigen::Vector3f> points;
  points.reserve(cloud.size());
  for (const pcl::PointXYZ& p : cloud.points) points.emplace_back(p.x, p.y, p.z);
  return R::Ok(std::move(points));
}

}  // namespace

Result<std::vector<Eigen::Vector3f>> ReadCloud(const std::filesystem::path& path) {
  // the checks above keep PCL off what it misreads; what they miss still ends as an error value
  try {
    return ReadCloudOrThrow(path);
  } catch (const std::exception& e) {
    return Result<std::vector<Eigen::Vector3f>>::Error("cannot parse " + path.string() + ": " +
                                                       e.what());
  }
}

Result<Unit> WriteCloudPcd(const std::filesystem::path& path,
                           const std::vector<Eigen::Vector3f>& points, bool ascii) {
  QuietPcl();
  pcl::PointCloud<pcl::PointXYZ> cloud;
  cloud.points.reserve(points.size());
  for (const Eigen::Vector3f& p : points) cloud.points.emplace_back(p.x(), p.y(), p.z());
  cloud.width = static_cast<uint32_t>(cloud.points.size());
  cloud.height = 1;
  cloud.is_dense = std::all_of(points.begin(), points.end(),
                               [](const Eigen::Vector3f& p) { return p.allFinite(); });
  pcl::PCDWriter writer;
  const int status = ascii ? writer.writeASCII(path.string(), cloud)
                           : writer.writeBinaryCompressed(path.string(), cloud);
  if (status < 0) return Result<Unit>::Error("cannot write " + path.string());
  return Result<Unit>::Ok({});
}

}  // namespace binpick::storage
