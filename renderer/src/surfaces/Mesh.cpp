// Meshes from and to files through Assimp (Surfaces.h: loadMesh, saveMesh).
#include <cmath>
#include <fstream>
#include <sstream>
#include <memory>
#include <string>
#include <system_error>

#include <assimp/Exporter.hpp>
#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include "slitview/renderer/Error.h"
#include "slitview/renderer/Surfaces.h"

namespace slitview {

namespace {
bool finite3(const glm::dvec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

// Assimp 5.2's PLY reader loops forever on a header without end_header and
// reads past short bodies: the header is checked here first. It must start
// with "ply", name a format, end with end_header within 64 KiB, and its
// elements must fit the file (binary: every fixed-size property of every
// element, lists at least their count; ASCII: one line per element).
void checkPlyHeader(const std::filesystem::path& path) {
  const std::string name = path.string();
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(concat(name, ": cannot be read"));
  std::string head(65536, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(in.gcount()));
  const std::uintmax_t fileSize = std::filesystem::file_size(path);
  std::istringstream lines(head);
  std::string line;
  auto next = [&]() -> bool {
    if (!std::getline(lines, line)) return false;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    return true;
  };
  if (!next() || line != "ply") throw InputError(concat(name, ": not a PLY file (the first line must be 'ply')"));
  std::string format;
  struct Element {
    std::string name;
    std::uintmax_t count = 0;
    std::uintmax_t fixedBytes = 0;  // binary: fixed properties plus list counts
    std::vector<bool> lists;        // per property: a list (count, then items)
    std::vector<std::string> names;
  };
  std::vector<Element> elements;
  auto typeBytes = [&](const std::string& t) -> int {
    if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
    if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
    if (t == "int" || t == "uint" || t == "float" || t == "int32" || t == "uint32" || t == "float32") return 4;
    if (t == "double" || t == "float64") return 8;
    throw InputError(concat(name, ": header: unknown property type '", t, "'"));
  };
  bool ended = false;
  while (next()) {
    std::istringstream ws(line);
    std::string word;
    ws >> word;
    if (word == "end_header") {
      ended = true;
      break;
    }
    if (word == "format") {
      ws >> format;
      if (format != "ascii" && format != "binary_little_endian" && format != "binary_big_endian")
        throw InputError(concat(name, ": header: unknown format '", format, "'"));
    } else if (word == "element") {
      Element e;
      long long count = -1;
      ws >> e.name >> count;
      if (!ws || count < 0) throw InputError(concat(name, ": header: bad element line '", line, "'"));
      e.count = static_cast<std::uintmax_t>(count);
      elements.push_back(e);
    } else if (word == "property") {
      if (elements.empty()) throw InputError(concat(name, ": header: a property before any element"));
      std::string type;
      ws >> type;
      if (type == "list") {
        std::string countType, itemType;
        std::string propName;
        ws >> countType >> itemType >> propName;
        elements.back().fixedBytes += static_cast<std::uintmax_t>(typeBytes(countType));
        typeBytes(itemType);
        elements.back().lists.push_back(true);
        elements.back().names.push_back(propName);
      } else {
        elements.back().fixedBytes += static_cast<std::uintmax_t>(typeBytes(type));
        std::string propName;
        ws >> propName;
        elements.back().lists.push_back(false);
        elements.back().names.push_back(propName);
      }
    } else if (word != "comment" && word != "obj_info" && !word.empty()) {
      throw InputError(concat(name, ": header: unexpected line '", line, "'"));
    }
  }
  if (!ended) throw InputError(concat(name, ": header: no end_header (truncated or not a PLY header)"));
  if (format.empty()) throw InputError(concat(name, ": header: no format line"));
  const std::streamoff pos = lines.tellg();
  const std::uintmax_t headerBytes = pos < 0 ? head.size() : static_cast<std::uintmax_t>(pos);
  const std::uintmax_t body = fileSize > headerBytes ? fileSize - headerBytes : 0;
  if (format == "ascii") {
    // Each element takes a line holding exactly its properties (a list: its
    // count, then that many items); faces name vertices that exist and have
    // at least three. Assimp 5.2 reads past its arrays otherwise (found by
    // fuzz_mesh: one vertex line more than declared, read as a face).
    std::ifstream all(path, std::ios::binary);
    all.seekg(static_cast<std::streamoff>(fileSize - body));
    std::string l;
    std::uintmax_t vertices = 0, lineNo = 0;
    for (const Element& e : elements) {
      if (e.name == "vertex") vertices = e.count;
      for (std::uintmax_t k = 0; k < e.count; ++k) {
        do {
          if (!std::getline(all, l))
            throw InputError(concat(name, ": the body ends in element ", e.name, " ", k, " of ", e.count));
          ++lineNo;
        } while (l.find_first_not_of(" \t\r") == std::string::npos);
        std::istringstream ls(l);
        auto number = [&](double& v) -> bool { return static_cast<bool>(ls >> v); };
        for (std::size_t q = 0; q < e.lists.size(); ++q) {
          double v = 0.0;
          if (!number(v)) throw InputError(concat(name, ": body line ", lineNo, ": too few values for element ", e.name));
          if (!e.lists[q]) continue;
          if (!(v >= 0.0) || v != std::floor(v) || v > 1e6)
            throw InputError(concat(name, ": body line ", lineNo, ": list count ", v, " is not a count"));
          const bool indices = e.name == "face" && (e.names[q] == "vertex_indices" || e.names[q] == "vertex_index");
          if (indices && v < 3) throw InputError(concat(name, ": body line ", lineNo, ": a face of ", v, " vertices"));
          for (double n = 0; n < v; ++n) {
            double idx = 0.0;
            if (!number(idx)) throw InputError(concat(name, ": body line ", lineNo, ": the list holds fewer than ", v, " items"));
            if (indices && (!(idx >= 0.0) || idx != std::floor(idx) || idx >= static_cast<double>(vertices)))
              throw InputError(concat(name, ": body line ", lineNo, ": vertex index ", idx, " of ", vertices, " vertices"));
          }
        }
        std::string extra;
        if (ls >> extra) throw InputError(concat(name, ": body line ", lineNo, ": more values than element ", e.name, " has"));
      }
    }
  } else {
    std::uintmax_t need = 0;
    for (const Element& e : elements) {
      if (e.fixedBytes > 0 && e.count > body / e.fixedBytes)
        throw InputError(concat(name, ": element ", e.name, ": ", e.count, " of at least ", e.fixedBytes,
                                " bytes do not fit the file's ", body, " bytes after the header"));
      need += e.count * e.fixedBytes;
    }
    if (need > body)
      throw InputError(concat(name, ": the header's elements need at least ", need, " bytes, the file holds ", body,
                              " after the header"));
  }
}

std::string lowerExtension(const std::filesystem::path& p) {
  std::string e = p.extension().string();
  for (char& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}
}  // namespace

void Mesh::validate(const std::string& what) const {
  if (!normals.empty() && normals.size() != vertices.size())
    throw InputError(concat(what, ": ", normals.size(), " normals for ", vertices.size(), " vertices"));
  for (std::size_t i = 0; i < vertices.size(); ++i)
    if (!finite3(vertices[i])) throw InputError(concat(what, ": vertex ", i, " is not finite"));
  for (std::size_t i = 0; i < normals.size(); ++i)
    if (!finite3(normals[i])) throw InputError(concat(what, ": normal ", i, " is not finite"));
  for (std::size_t i = 0; i < triangles.size(); ++i)
    for (std::uint32_t k : triangles[i])
      if (k >= vertices.size())
        throw InputError(concat(what, ": triangle ", i, " names vertex ", k, " of ", vertices.size()));
}

Mesh loadMesh(const std::filesystem::path& path) {
  const std::string name = path.string();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw InputError(concat(name, ": no such mesh file"));
  const std::string ext = lowerExtension(path);
  if (ext != ".obj" && ext != ".ply" && ext != ".stl")
    throw InputError(concat(name, ": mesh files must be .obj, .ply or .stl (got '", ext, "')"));
  if (ext == ".ply") checkPlyHeader(path);
  Assimp::Importer importer;
  // Points and lines are dropped; every node's transform is applied to its
  // meshes; polygons are triangulated here (as fans), not by Assimp's
  // Triangulate step: Debian builds Assimp with its assertions on, and that
  // step aborts on faces a corrupt file declares (found by fuzz_mesh: an ASCII
  // PLY with a mutated count, TriangulateProcess.cpp:238).
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const aiScene* scene =
      importer.ReadFile(name, aiProcess_PreTransformVertices | aiProcess_SortByPType | aiProcess_ValidateDataStructure);
  if (!scene) throw InputError(concat(name, ": not a readable mesh (", importer.GetErrorString(), ")"));
  if (scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE) throw InputError(concat(name, ": the mesh file is incomplete"));
  Mesh m;
  bool allNormals = true;
  for (unsigned i = 0; i < scene->mNumMeshes; ++i) {
    const aiMesh* am = scene->mMeshes[i];
    if (!(am->mPrimitiveTypes & (aiPrimitiveType_TRIANGLE | aiPrimitiveType_POLYGON))) continue;
    allNormals = allNormals && am->HasNormals();
  }
  for (unsigned i = 0; i < scene->mNumMeshes; ++i) {
    const aiMesh* am = scene->mMeshes[i];
    if (!(am->mPrimitiveTypes & (aiPrimitiveType_TRIANGLE | aiPrimitiveType_POLYGON))) continue;
    const std::size_t base = m.vertices.size();
    for (unsigned v = 0; v < am->mNumVertices; ++v) {
      const aiVector3D& p = am->mVertices[v];
      m.vertices.emplace_back(p.x, p.y, p.z);
      if (allNormals) {
        const aiVector3D& n = am->mNormals[v];
        glm::dvec3 nn(n.x, n.y, n.z);
        double l = glm::length(nn);
        if (!(l > 0.0) || !std::isfinite(l)) {
          allNormals = false;  // a vertex without a usable normal: face normals for all
          m.normals.clear();
        } else {
          m.normals.push_back(nn / l);
        }
      }
    }
    for (unsigned f = 0; f < am->mNumFaces; ++f) {
      const aiFace& face = am->mFaces[f];
      if (face.mNumIndices < 3) continue;
      for (unsigned k = 0; k < face.mNumIndices; ++k)
        if (face.mIndices[k] >= am->mNumVertices)
          throw InputError(concat(name, ": face ", f, " of mesh ", i, " names vertex ", face.mIndices[k], " of ",
                                  am->mNumVertices));
      // A polygon as a fan around its first vertex.
      for (unsigned k = 1; k + 1 < face.mNumIndices; ++k)
        m.triangles.push_back({static_cast<std::uint32_t>(base + face.mIndices[0]),
                               static_cast<std::uint32_t>(base + face.mIndices[k]),
                               static_cast<std::uint32_t>(base + face.mIndices[k + 1])});
    }
  }
  if (!allNormals) m.normals.clear();
  if (m.triangles.empty()) throw InputError(concat(name, ": holds no triangles"));
  m.validate(name);
  return m;
}

void saveMesh(const std::filesystem::path& path, const Mesh& mesh) {
  const std::string name = path.string();
  const std::string ext = lowerExtension(path);
  const char* format = ext == ".obj" ? "objnomtl" : ext == ".ply" ? "plyb" : ext == ".stl" ? "stlb" : nullptr;
  if (!format) throw SettingsError(concat(name, ": mesh output must end in .obj, .ply or .stl"));
  mesh.validate(name);
  if (mesh.triangles.empty()) throw SettingsError(concat(name, ": the mesh has no triangles to write"));
  // aiScene's destructor frees what is put into it with new[].
  auto scene = std::make_unique<aiScene>();
  scene->mRootNode = new aiNode();
  scene->mRootNode->mNumMeshes = 1;
  scene->mRootNode->mMeshes = new unsigned[1]{0};
  scene->mNumMaterials = 1;
  scene->mMaterials = new aiMaterial*[1]{new aiMaterial()};
  scene->mNumMeshes = 1;
  scene->mMeshes = new aiMesh*[1]{new aiMesh()};
  aiMesh* am = scene->mMeshes[0];
  am->mMaterialIndex = 0;
  am->mPrimitiveTypes = aiPrimitiveType_TRIANGLE;
  am->mNumVertices = static_cast<unsigned>(mesh.vertices.size());
  am->mVertices = new aiVector3D[am->mNumVertices];
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    const glm::dvec3& p = mesh.vertices[i];
    am->mVertices[i] = aiVector3D(static_cast<ai_real>(p.x), static_cast<ai_real>(p.y), static_cast<ai_real>(p.z));
  }
  if (!mesh.normals.empty()) {
    am->mNormals = new aiVector3D[am->mNumVertices];
    for (std::size_t i = 0; i < mesh.normals.size(); ++i) {
      const glm::dvec3& n = mesh.normals[i];
      am->mNormals[i] = aiVector3D(static_cast<ai_real>(n.x), static_cast<ai_real>(n.y), static_cast<ai_real>(n.z));
    }
  }
  am->mNumFaces = static_cast<unsigned>(mesh.triangles.size());
  am->mFaces = new aiFace[am->mNumFaces];
  for (std::size_t i = 0; i < mesh.triangles.size(); ++i) {
    aiFace& f = am->mFaces[i];
    f.mNumIndices = 3;
    f.mIndices = new unsigned[3]{mesh.triangles[i][0], mesh.triangles[i][1], mesh.triangles[i][2]};
  }
  Assimp::Exporter exporter;
  if (exporter.Export(scene.get(), format, name) != AI_SUCCESS)
    throw InputError(concat(name, ": cannot write the mesh (", exporter.GetErrorString(), ")"));
}

}  // namespace slitview
