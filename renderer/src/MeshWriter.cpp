// Mesh writers: OBJ, PLY, STL (MeshWriter.h).
#include "slitview/renderer/MeshWriter.h"

#include <cctype>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <system_error>

#include "slitview/renderer/Error.h"

namespace slitview {

namespace fs = std::filesystem;

namespace {

std::string lowerExt(const fs::path& file) {
  std::string e = file.extension().string();
  for (auto& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

template <typename T>
void put(std::ofstream& f, T v) {
  // Little-endian hosts only (x86-64, aarch64), as the readers assume.
  f.write(reinterpret_cast<const char*>(&v), sizeof(T));
}

void writeObj(std::ofstream& f, const TriangleMesh& m) {
  f << "# slitview isosurface: " << m.positions.size() << " vertices, " << m.triangleCount() << " triangles\n";
  char buf[128];
  for (const auto& p : m.positions) {
    std::snprintf(buf, sizeof buf, "v %.9g %.9g %.9g\n", p.x, p.y, p.z);
    f << buf;
  }
  for (const auto& n : m.normals) {
    std::snprintf(buf, sizeof buf, "vn %.6f %.6f %.6f\n", n.x, n.y, n.z);
    f << buf;
  }
  for (std::size_t t = 0; t + 2 < m.indices.size(); t += 3) {
    auto a = m.indices[t] + 1, b = m.indices[t + 1] + 1, c = m.indices[t + 2] + 1;
    f << "f " << a << "//" << a << ' ' << b << "//" << b << ' ' << c << "//" << c << '\n';
  }
}

void writePly(std::ofstream& f, const TriangleMesh& m) {
  f << "ply\nformat binary_little_endian 1.0\ncomment slitview isosurface, mm\n"
    << "element vertex " << m.positions.size() << "\n"
    << "property float x\nproperty float y\nproperty float z\n"
    << "property float nx\nproperty float ny\nproperty float nz\n"
    << "element face " << m.triangleCount() << "\n"
    << "property list uchar int vertex_indices\nend_header\n";
  for (std::size_t i = 0; i < m.positions.size(); ++i) {
    for (int k = 0; k < 3; ++k) put(f, static_cast<float>(m.positions[i][k]));
    for (int k = 0; k < 3; ++k) put(f, static_cast<float>(m.normals[i][k]));
  }
  for (std::size_t t = 0; t + 2 < m.indices.size(); t += 3) {
    put(f, static_cast<std::uint8_t>(3));
    for (int k = 0; k < 3; ++k) put(f, static_cast<std::int32_t>(m.indices[t + k]));
  }
}

void writeStl(std::ofstream& f, const TriangleMesh& m) {
  char header[80] = {};
  std::snprintf(header, sizeof header, "slitview isosurface (mm)");
  f.write(header, 80);
  put(f, static_cast<std::uint32_t>(m.triangleCount()));
  for (std::size_t t = 0; t + 2 < m.indices.size(); t += 3) {
    const auto& a = m.positions[m.indices[t]];
    const auto& b = m.positions[m.indices[t + 1]];
    const auto& c = m.positions[m.indices[t + 2]];
    glm::dvec3 n = glm::cross(b - a, c - a);
    double len = glm::length(n);
    n = len > 0.0 ? n / len : glm::dvec3(0.0);
    for (const auto& v : {n, a, b, c})
      for (int k = 0; k < 3; ++k) put(f, static_cast<float>(v[k]));
    put(f, static_cast<std::uint16_t>(0));
  }
}

}  // namespace

bool isMeshFileName(const fs::path& file) {
  std::string e = lowerExt(file);
  return e == ".obj" || e == ".ply" || e == ".stl";
}

void writeMesh(const fs::path& file, const TriangleMesh& mesh, const std::string& flag) {
  std::string e = lowerExt(file);
  if (!isMeshFileName(file))
    throw SettingsError(concat(flag, ": '", file.string(), "' must end in .obj, .ply or .stl"));
  if (mesh.triangleCount() > 0xFFFFFFFFull || mesh.positions.size() > 0x7FFFFFFFull)
    throw SettingsError(concat(flag, ": the mesh is too large for the file formats (", mesh.triangleCount(), " triangles)"));
  std::error_code ec;
  if (file.has_parent_path()) fs::create_directories(file.parent_path(), ec);
  fs::path tmp = file;
  tmp += ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary);
    if (!f) throw InputError(concat(file.string(), ": cannot open for writing"));
    if (e == ".obj") writeObj(f, mesh);
    else if (e == ".ply") writePly(f, mesh);
    else writeStl(f, mesh);
    f.close();
    if (!f) {
      fs::remove(tmp, ec);
      throw InputError(concat(file.string(), ": write failed"));
    }
  }
  fs::rename(tmp, file, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw InputError(concat(file.string(), ": cannot rename the written file into place"));
  }
}

}  // namespace slitview
