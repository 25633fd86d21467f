#include "storage/cloud_io.h"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <fstream>

#include <gtest/gtest.h>

#include "core/file_io.h"
#include "tests/test_dir.h"

namespace binpick::storage {
namespace {

class CloudIoTest : public ::testing::Test {
 protected:
  binpick::testing::TestDir test_dir_{"binpick_cloud_io_"};
  const std::filesystem::path& dir_ = test_dir_.path();
  const std::vector<Eigen::Vector3f> points_ = {
      {0.1f, -0.2f, 0.3f}, {1.5f, 2.25f, -3.125f}, {0, 0, 0}};
};

TEST_F(CloudIoTest, PcdRoundTripsCompressedAndAscii) {
  for (const bool ascii : {false, true}) {
    const auto path = dir_ / (ascii ? "a.pcd" : "c.pcd");
    ASSERT_TRUE(WriteCloudPcd(path, points_, ascii));
    const auto read = ReadCloud(path);
    ASSERT_TRUE(read) << read.error();
    ASSERT_EQ(read.value().size(), points_.size());
    for (std::size_t i = 0; i < points_.size(); ++i)
      EXPECT_TRUE(read.value()[i].isApprox(points_[i], 1e-6f));
  }
}

TEST_F(CloudIoTest, ReadsAHandWrittenBinaryPcdAndPly) {
  // binary PCD written byte by byte, as another tool would
  {
    std::ofstream out(dir_ / "b.pcd", std::ios::binary);
    out << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH "
           "2\nHEIGHT 1\n"
           "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA binary\n";
    const float data[6] = {1, 2, 3, 4, 5, 6};
    out.write(reinterpret_cast<const char*>(data), sizeof(data));
  }
  auto pcd = ReadCloud(dir_ / "b.pcd");
  ASSERT_TRUE(pcd) << pcd.error();
  ASSERT_EQ(pcd.value().size(), 2u);
  EXPECT_EQ(pcd.value()[1], Eigen::Vector3f(4, 5, 6));
  {
    std::ofstream out(dir_ / "p.ply");
    out << "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty "
           "float z\n"
           "end_header\n0.5 0.25 1\n-1 2 3\n";
  }
  auto ply = ReadCloud(dir_ / "p.ply");
  ASSERT_TRUE(ply) << ply.error();
  ASSERT_EQ(ply.value().size(), 2u);
  EXPECT_EQ(ply.value()[0], Eigen::Vector3f(0.5f, 0.25f, 1));
}

TEST_F(CloudIoTest, BadFilesAreErrorsNotCrashes) {
  EXPECT_NE(ReadCloud(dir_ / "missing.pcd").error().find("no such cloud file"), std::string::npos);
  std::ofstream(dir_ / "junk.pcd") << "this is not a point cloud\n";
  EXPECT_FALSE(ReadCloud(dir_ / "junk.pcd"));
  std::ofstream(dir_ / "empty.pcd").close();
  EXPECT_FALSE(ReadCloud(dir_ / "empty.pcd"));
  std::ofstream(dir_ / "junk.ply") << "ply\nformat ascii 1.0\nnonsense\n";
  EXPECT_FALSE(ReadCloud(dir_ / "junk.ply"));
  std::ofstream(dir_ / "noxyz.ply")
      << "ply\nformat ascii 1.0\nelement vertex 1\nproperty float u\nend_header\n1\n";
  EXPECT_NE(ReadCloud(dir_ / "noxyz.ply").error().find("no x, y, z"), std::string::npos);
  std::ofstream(dir_ / "cloud.xyz") << "1 2 3\n";
  EXPECT_NE(ReadCloud(dir_ / "cloud.xyz").error().find(".pcd or .ply"), std::string::npos);
}

// Inputs the fuzzer found (scripts/fuzz.sh cloud-pcd, cloud-ply): PCL's conversion read the
// first point of an empty cloud. No points is an empty cloud; points the data cannot hold are
// an error.
TEST_F(CloudIoTest, NoPointsAndTruncatedDataAreErrorsNotCrashes) {
  std::ofstream(dir_ / "fuzz.pcd", std::ios::binary)
      << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYP# .PE ";
  const auto pcd = ReadCloud(dir_ / "fuzz.pcd");
  EXPECT_TRUE(!pcd || pcd.value().empty());
  std::ofstream(dir_ / "fuzz.ply", std::ios::binary)
      << "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
         "property float z\nend_header\n0 0 0\n0.1 0.2 0.3\n";
  const auto ply = ReadCloud(dir_ / "fuzz.ply");
  ASSERT_TRUE(ply) << ply.error();
  EXPECT_TRUE(ply.value().empty());  // it declares no vertices
  // a binary PCD that declares more points than it holds
  std::ofstream(dir_ / "short.pcd", std::ios::binary)
      << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
         "WIDTH 1000\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 1000\nDATA binary\n"
      << std::string(24, '\0');
  EXPECT_FALSE(ReadCloud(dir_ / "short.pcd"));
}

// More inputs the fuzzer found (mesh-stl, mesh-ply): VTK allocated 8 GB for a binary STL's
// declared triangles, and read a truncated ASCII PLY's missing value through a null pointer.
TEST_F(CloudIoTest, MeshesThatDeclareMoreThanTheyHoldAreErrors) {
  std::string stl(80, 'x');
  stl += std::string("\xff\xff\xff\x0f", 4);  // 268 million triangles
  stl += std::string(50, '\0');
  const auto big =
      ParseMesh("stl", std::span(reinterpret_cast<const uint8_t*>(stl.data()), stl.size()));
  ASSERT_FALSE(big);
  EXPECT_NE(big.error().find("declares 268435455 triangles in 134 bytes"), std::string::npos)
      << big.error();
  const std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n00\nele3 0 1 2\n";
  const auto cut =
      ParseMesh("ply", std::span(reinterpret_cast<const uint8_t*>(ply.data()), ply.size()));
  ASSERT_FALSE(cut);
  EXPECT_NE(cut.error().find("a PLY body that ends or breaks inside element 'vertex'"),
            std::string::npos)
      << cut.error();
  // the well-formed triangle still reads
  const std::string good =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  const auto tri =
      ParseMesh("ply", std::span(reinterpret_cast<const uint8_t*>(good.data()), good.size()));
  ASSERT_TRUE(tri) << tri.error();
  EXPECT_EQ(tri.value().faces.size(), 1u);
}

// The fuzzer's second round: headers PCL and VTK half-parse.
TEST_F(CloudIoTest, MalformedHeadersAreErrorsNotCrashes) {
  std::ofstream(dir_ / "type.pcd", std::ios::binary)
      << "# .PCD v0.7RSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F ^ F\nCOUNT 1 1 1\nWIDTH 2\n"
         "HEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA.ascii\n0 0 0\n0.1_ 0.2 0.3\n";
  EXPECT_FALSE(ReadCloud(dir_ / "type.pcd"));
  std::ofstream(dir_ / "minus.ply", std::ios::binary)
      << "ply\nformat ascii 1.0\nelement vertex -1\nproperty float x\nproperty float y\n"
         "property float z\nend_header\n0 0\n0.1 \n";
  const auto minus = ReadCloud(dir_ / "minus.ply");
  ASSERT_FALSE(minus);
  EXPECT_NE(minus.error().find("a name and a count up to 1e8"), std::string::npos) << minus.error();
  const std::string ply =
      "ply\nformat ascii 1.0\nelement vertoat z\nelement face 1\n"
      "property list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  EXPECT_FALSE(
      ParseMesh("ply", std::span(reinterpret_cast<const uint8_t*>(ply.data()), ply.size())));
  const std::string named =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int 6ertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  const auto list =
      ParseMesh("ply", std::span(reinterpret_cast<const uint8_t*>(named.data()), named.size()));
  ASSERT_FALSE(list);
  EXPECT_NE(list.error().find("without a vertex_indices (or vertex_index) list"), std::string::npos)
      << list.error();
  std::string stl = "solidViVsualization T";
  stl += std::string(64, '\0') + "ooation Tooli";
  stl.resize(96, '\xff');
  EXPECT_FALSE(
      ParseMesh("stl", std::span(reinterpret_cast<const uint8_t*>(stl.data()), stl.size())));
}

// The fuzzer's third round (cloud-pcd, cloud-ply): PCL takes "DATA…" for a DATA line and reads
// a value it lacks (an exception out of its header parser), and asserts that an obj_info line
// after white space starts with obj_info (an abort).
TEST_F(CloudIoTest, HeaderLinesPclMisreadsAreErrorsNotCrashes) {
  static const char kPcd[] =
      "# .PCD v0SIDATAON/0.7\nFIELDS \210\337\206\nDATA\377\377\377U\346\263z\nSIZE T\n Y4 44PE  "
      "0.7\nFIELDS x y \263z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2 1 1 1\nWIDTH 2\n"
      "HEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n0 0 0\n0.1 0.2 0.\0004\n\377\377";
  std::ofstream(dir_ / "data.pcd", std::ios::binary).write(kPcd, sizeof(kPcd) - 1);
  const auto pcd = ReadCloud(dir_ / "data.pcd");
  ASSERT_FALSE(pcd);
  EXPECT_NE(pcd.error().find("a PCD header line 'DATA"), std::string::npos) << pcd.error();
  std::ofstream(dir_ / "twice.pcd", std::ios::binary)
      << "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\n"
         "DATA ascii\n0 0 0\n";
  const auto twice = ReadCloud(dir_ / "twice.pcd");
  ASSERT_FALSE(twice);
  EXPECT_NE(twice.error().find("two WIDTH lines"), std::string::npos) << twice.error();
  static const char kPly[] =
      "ply\n\n\n\n\n\n\n\n\n\n\n\n\n\n\013obj_info\n\n\n\n\n\n\n\n\n\n\n\n\nobj_info\n\n\n\n\n\n\n"
      "format ascii 1.0\nelement vertex 1\nproperty float x\n\nend_header\n0 ";
  std::ofstream(dir_ / "info.ply", std::ios::binary).write(kPly, sizeof(kPly) - 1);
  const auto ply = ReadCloud(dir_ / "info.ply");
  ASSERT_FALSE(ply);
  EXPECT_NE(ply.error().find("starts with white space"), std::string::npos) << ply.error();
  // a well-formed file still reads
  std::ofstream(dir_ / "ok.pcd", std::ios::binary)
      << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\n"
         "HEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 1\nDATA ascii\n0.1 0.2 0.3\n";
  const auto ok = ReadCloud(dir_ / "ok.pcd");
  ASSERT_TRUE(ok) << ok.error();
  EXPECT_EQ(ok.value().size(), 1u);
}

// binpick reads PLY meshes itself (storage/ply_mesh.cc): VTK 9.1's reader freed a bad pointer
// when the vertex element lacked y and z (the fuzzer's mesh-ply target).
core::Result<core::TriangleMesh> PlyMesh(const std::string& bytes) {
  return ParseMesh("ply", std::span(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()));
}

std::string PlyHeader(const std::string& format, const std::string& vertex_type,
                      const std::string& index_type, int faces) {
  return "ply\nformat " + format + " 1.0\ncomment a unit square\nelement vertex 4\nproperty " +
         vertex_type + " x\nproperty " + vertex_type + " y\nproperty " + vertex_type +
         " z\nproperty uchar red\nelement face " + std::to_string(faces) +
         "\nproperty list uchar " + index_type + " vertex_indices\nend_header\n";
}

template <typename T>
void Put(std::string* out, T v, bool big) {
  char raw[sizeof(T)];
  std::memcpy(raw, &v, sizeof(T));
  if (big) std::reverse(raw, raw + sizeof(T));
  out->append(raw, sizeof(T));
}

TEST_F(CloudIoTest, PlyMeshesReadInEveryEncodingAndPolygonsBecomeFans) {
  const double square[4][3] = {{0, 0, 0}, {0.01, 0, 0}, {0.01, 0.02, 0}, {0, 0.02, 0.005}};
  // ASCII: one quad, split into the fan (0 1 2) (0 2 3)
  std::string ascii = PlyHeader("ascii", "float", "int", 1);
  for (const auto& v : square)
    ascii +=
        std::to_string(v[0]) + " " + std::to_string(v[1]) + " " + std::to_string(v[2]) + " 255\n";
  ascii += "4 0 1 2 3\n";
  const auto a = PlyMesh(ascii);
  ASSERT_TRUE(a) << a.error();
  ASSERT_EQ(a.value().vertices.size(), 4u);
  ASSERT_EQ(a.value().faces.size(), 2u);
  EXPECT_EQ(a.value().faces[0], Eigen::Vector3i(0, 1, 2));
  EXPECT_EQ(a.value().faces[1], Eigen::Vector3i(0, 2, 3));
  EXPECT_NEAR(a.value().vertices[3].z(), 0.005, 1e-9);
  // binary, both byte orders, doubles and 16-bit indices: the same mesh
  for (const bool big : {false, true}) {
    std::string bin =
        PlyHeader(big ? "binary_big_endian" : "binary_little_endian", "double", "ushort", 2);
    for (const auto& v : square) {
      for (double c : v) Put(&bin, c, big);
      Put<uint8_t>(&bin, 255, big);
    }
    for (const auto& f : {std::array<uint16_t, 3>{0, 1, 2}, std::array<uint16_t, 3>{0, 2, 3}}) {
      Put<uint8_t>(&bin, 3, big);
      for (uint16_t id : f) Put(&bin, id, big);
    }
    const auto b = PlyMesh(bin);
    ASSERT_TRUE(b) << (big ? "big endian: " : "little endian: ") << b.error();
    ASSERT_EQ(b.value().faces.size(), 2u);
    EXPECT_EQ(b.value().faces[1], Eigen::Vector3i(0, 2, 3));
    for (int k = 0; k < 4; ++k) {
      EXPECT_EQ(b.value().vertices[k], Eigen::Vector3d(square[k][0], square[k][1], square[k][2]));
    }
    // cut short inside the last face
    const auto cut = PlyMesh(bin.substr(0, bin.size() - 1));
    ASSERT_FALSE(cut);
    EXPECT_NE(cut.error().find("ends inside a list of element 'face'"), std::string::npos)
        << cut.error();
  }
}

TEST_F(CloudIoTest, BadPlyMeshesAreOneLineErrors) {
  const auto expect = [&](const std::string& bytes, const std::string& why) {
    const auto m = PlyMesh(bytes);
    ASSERT_FALSE(m) << why;
    EXPECT_NE(m.error().find(why), std::string::npos) << m.error();
  };
  // the fuzzer's input: a vertex element with x only
  expect(
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nelement face 1\n"
      "property list uchar int vertex_indices\nend_header\n0\n1\n2\n3 0 1 2\n",
      "without scalar x, y and z");
  const std::string header = PlyHeader("ascii", "float", "int", 1);
  const std::string vertices = "0 0 0 1\n1 0 0 1\n1 1 0 1\n0 1 0 1\n";
  expect(header + vertices + "3 0 1 4\n", "a PLY face naming vertex 4.000000 of 4");
  expect(header + vertices + "3 0 1 -1\n", "naming vertex -1");
  expect(header + vertices + "2000 0 1 2\n", "a PLY list of length 2000");
  expect(header + "0 0 nan 1\n", "ends or breaks inside element 'vertex'");
  expect(PlyHeader("ascii", "float", "int", 0) + vertices, "no triangles");
  expect("ply\nformat ascii 2.0\nend_header\n", "a PLY format line");
  expect(
      "ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int vertex_indices\n"
      "end_header\n3 0 1 2\n",
      "without a vertex element");
  expect("ply\nformat ascii 1.0\nelement vertex 1\nproperty list float int x\nend_header\n",
         "a PLY list property line");
  // the fuzzer's second input: a list of another element holding an index beyond int (it was
  // converted to int before being read past, undefined behaviour); read past, it is harmless
  const auto other = PlyMesh(
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement afce 1\nproperty list uchar int vertex_indices\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n0 1 0\n2 8888888888888888888000 3\n3 0 1 2\n");
  ASSERT_TRUE(other) << other.error();
  EXPECT_EQ(other.value().faces.size(), 1u);
}

TEST_F(CloudIoTest, StlMeshRoundTrip) {
  const core::TriangleMesh box = core::MakeBoxMesh({0.1, 0.2, 0.3});
  ASSERT_TRUE(WriteMeshStl(dir_ / "box.stl", box));
  const auto read = ReadMesh(dir_ / "box.stl");
  ASSERT_TRUE(read) << read.error();
  EXPECT_EQ(read.value().faces.size(), 12u);
  const core::Box b = read.value().Bounds();
  EXPECT_TRUE(b.hi.isApprox(Eigen::Vector3d(0.05, 0.1, 0.15), 1e-6));
  EXPECT_FALSE(ReadMesh(dir_ / "none.stl"));
}

TEST_F(CloudIoTest, AtomicWriteLeavesNoTemporaryFile) {
  const std::vector<uint8_t> bytes = {1, 2, 3};
  ASSERT_TRUE(core::WriteFileAtomic(dir_ / "f.bin", bytes));
  EXPECT_EQ(core::ReadBinaryFile(dir_ / "f.bin").value(), bytes);
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir_)) files += e.is_regular_file();
  EXPECT_EQ(files, 1);
  EXPECT_FALSE(core::WriteFileAtomic(dir_ / "no_such_dir" / "f.bin", bytes));
}

}  // namespace
}  // namespace binpick::storage
