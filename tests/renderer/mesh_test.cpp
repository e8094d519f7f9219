// Mesh files through Assimp (Surfaces.h: loadMesh, saveMesh): a cube
// written and read back as OBJ, PLY and STL keeps its geometry; malformed
// files are refused with InputError naming the file (among them the PLY
// headers that make Assimp 5.2 hang, found by mutating valid files).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>

#include "TestSupport.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/Surfaces.h"

using namespace slitview;

namespace {

// The cube [lo, hi]^3 as 12 outward-wound triangles over 8 vertices.
Mesh cube(double lo, double hi) {
  Mesh m;
  for (int i = 0; i < 8; ++i) m.vertices.emplace_back(i & 1 ? hi : lo, i & 2 ? hi : lo, i & 4 ? hi : lo);
  m.triangles = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                 {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  return m;
}

double signedVolume(const Mesh& m) {
  double v = 0.0;
  for (const auto& t : m.triangles)
    v += glm::dot(m.vertices[t[0]], glm::cross(m.vertices[t[1]], m.vertices[t[2]])) / 6.0;
  return v;
}

void expectRefused(const std::filesystem::path& p, const std::string& what) {
  try {
    loadMesh(p);
    ADD_FAILURE() << what << ": accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(p.string()), std::string::npos) << e.what();
  }
}

}  // namespace

TEST(Mesh, CubeRoundTripsThroughObjPlyAndStl) {
  auto dir = test::outputDir("mesh_roundtrip");
  Mesh c = cube(-10.0, 20.0);
  ASSERT_NEAR(signedVolume(c), 27000.0, 1e-9);
  for (const char* ext : {".obj", ".ply", ".stl"}) {
    auto p = dir / (std::string("cube") + ext);
    saveMesh(p, c);
    Mesh r = loadMesh(p);
    EXPECT_EQ(r.triangles.size(), 12u) << ext;
    // The enclosed volume (orientation kept) and the bounding box, exactly
    // (the coordinates are small integers, exact in float).
    EXPECT_NEAR(signedVolume(r), 27000.0, 1e-6) << ext;
    glm::dvec3 lo(1e9), hi(-1e9);
    for (const auto& v : r.vertices) lo = glm::min(lo, v), hi = glm::max(hi, v);
    EXPECT_EQ(lo, glm::dvec3(-10.0)) << ext;
    EXPECT_EQ(hi, glm::dvec3(20.0)) << ext;
  }
}

TEST(Mesh, ReadsAHandWrittenObjWithQuadsAndNormals) {
  auto dir = test::outputDir("mesh_obj");
  // One quad (triangulated into two triangles) with per-vertex normals.
  test::writeText(dir / "quad.obj",
                  "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 2\nf 1//1 2//1 3//1 4//1\n");
  Mesh m = loadMesh(dir / "quad.obj");
  EXPECT_EQ(m.triangles.size(), 2u);
  ASSERT_EQ(m.normals.size(), m.vertices.size());
  for (const auto& n : m.normals) EXPECT_NEAR(glm::distance(n, glm::dvec3(0, 0, 1)), 0.0, 1e-12);
}

TEST(Mesh, MalformedFilesAreRefusedNamingTheFile) {
  auto dir = test::outputDir("mesh_bad");
  expectRefused(dir / "missing.obj", "a missing file");
  test::writeText(dir / "empty.obj", "");
  expectRefused(dir / "empty.obj", "an empty OBJ");
  test::writeText(dir / "points.obj", "v 0 0 0\nv 1 0 0\n");
  expectRefused(dir / "points.obj", "an OBJ without faces");
  test::writeText(dir / "badindex.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
  expectRefused(dir / "badindex.obj", "an OBJ face naming a missing vertex");
  test::writeText(dir / "garbage.ply", "this is not a ply file\n");
  expectRefused(dir / "garbage.ply", "a PLY without its header");
  test::writeText(dir / "truncated.ply",
                  "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                  "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n");
  expectRefused(dir / "truncated.ply", "a PLY with fewer vertices than its header");
  // A PLY header cut before end_header (Assimp 5.2 loops forever on it:
  // loadMesh checks the header first).
  test::writeText(dir / "noend.ply",
                  "ply\nformat binary_little_endian 1.0\ncomment x\nelement vertex 8\nproperty float x\nproperty flo");
  expectRefused(dir / "noend.ply", "a PLY header without end_header");
  // A binary PLY whose counts do not fit the file.
  test::writeText(dir / "short.ply",
                  "ply\nformat binary_little_endian 1.0\nelement vertex 1000000\nproperty float x\nproperty float y\n"
                  "property float z\nend_header\n0123456789");
  expectRefused(dir / "short.ply", "a binary PLY shorter than its header's elements");
  test::writeText(dir / "badtype.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty quad x\nend_header\n1\n");
  expectRefused(dir / "badtype.ply", "a PLY property of an unknown type");
  // A binary STL header that promises 1000 triangles and holds none.
  std::vector<unsigned char> stl(84, 0);
  stl[80] = 0xe8, stl[81] = 0x03;
  test::writeBytes(dir / "truncated.stl", stl);
  expectRefused(dir / "truncated.stl", "a truncated binary STL");
  test::writeText(dir / "mesh.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  expectRefused(dir / "mesh.off", "another extension");
}

TEST(Mesh, ValidateNamesTheFileAndTheBadElement) {
  Mesh m = cube(0.0, 1.0);
  m.triangles[3][1] = 99;
  try {
    m.validate("x.obj");
    ADD_FAILURE() << "accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("x.obj: triangle 3"), std::string::npos) << e.what();
  }
  m = cube(0.0, 1.0);
  m.vertices[2].y = std::nan("");
  EXPECT_THROW(m.validate("x.obj"), InputError);
  EXPECT_THROW(saveMesh("x.off", cube(0.0, 1.0)), SettingsError);
}

// fuzz_mesh's regression inputs (tests/data/fuzz/mesh/: the first byte
// picks .obj, .ply or .stl, the rest is the file, as tests/fuzz/fuzz_mesh.cpp
// reads them): each is read as a valid mesh or refused naming the file. The
// ASCII STL with a misspelt 'vertex' made Assimp leak the mesh it had built
// (suppressed as third-party, tests/fuzz/lsan.supp); it must be refused.
TEST(Mesh, FuzzRegressionInputsAreReadOrRefused) {
  const auto root = test::sourceDir() / "tests" / "data" / "fuzz" / "mesh";
  if (!std::filesystem::is_directory(root)) GTEST_SKIP() << "no fuzz regression inputs in " << root;
  const char* const names[] = {"input.obj", "input.ply", "input.stl"};
  int n = 0;
  for (const auto& f : std::filesystem::directory_iterator(root)) {
    std::ifstream in(f.path(), std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    ASSERT_FALSE(bytes.empty()) << f.path();
    const auto p = test::outputDir("mesh_fuzz_" + f.path().filename().string()) /
                   names[static_cast<unsigned char>(bytes[0]) % 3];
    std::ofstream(p, std::ios::binary) << bytes.substr(1);
    try {
      Mesh m = loadMesh(p);
      EXPECT_FALSE(m.triangles.empty()) << f.path();
      EXPECT_NO_THROW(m.validate(p.string())) << f.path();
      EXPECT_NE(f.path().filename().string(), "stl-ascii-misspelt-vertex") << "accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(p.string()), std::string::npos) << e.what();
    }
    ++n;
  }
  EXPECT_GE(n, 1);
}
