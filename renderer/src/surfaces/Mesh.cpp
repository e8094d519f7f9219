// Meshes from and to files through Assimp (Surfaces.h: loadMesh, saveMesh).
#include <cmath>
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
  Assimp::Importer importer;
  // Points and lines are dropped; polygons are triangulated; every node's
  // transform is applied to its meshes.
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const aiScene* scene = importer.ReadFile(
      name, aiProcess_Triangulate | aiProcess_PreTransformVertices | aiProcess_SortByPType | aiProcess_ValidateDataStructure);
  if (!scene) throw InputError(concat(name, ": not a readable mesh (", importer.GetErrorString(), ")"));
  if (scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE) throw InputError(concat(name, ": the mesh file is incomplete"));
  Mesh m;
  bool allNormals = true;
  for (unsigned i = 0; i < scene->mNumMeshes; ++i) {
    const aiMesh* am = scene->mMeshes[i];
    if (!(am->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
    allNormals = allNormals && am->HasNormals();
  }
  for (unsigned i = 0; i < scene->mNumMeshes; ++i) {
    const aiMesh* am = scene->mMeshes[i];
    if (!(am->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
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
      if (face.mNumIndices != 3) continue;
      std::array<std::uint32_t, 3> t{};
      for (int k = 0; k < 3; ++k) {
        if (face.mIndices[k] >= am->mNumVertices)
          throw InputError(concat(name, ": face ", f, " of mesh ", i, " names vertex ", face.mIndices[k], " of ",
                                  am->mNumVertices));
        t[k] = static_cast<std::uint32_t>(base + face.mIndices[k]);
      }
      m.triangles.push_back(t);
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
