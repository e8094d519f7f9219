// Scene files (SceneDescription.h): what a well-formed file gives (the
// transform composed as T Rz Ry Rx S), and malformed files refused with the
// file and the field named.
#include <gtest/gtest.h>

#include <cmath>

#include "TestSupport.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/SceneDescription.h"

using namespace slitview;

TEST(SceneDescription, ParsesVolumesLightCameraDisplay) {
  SceneDescription d = parseSceneDescription(R"({
    "volumes": [
      {"file": "a.nii", "tf": "ct-bone"},
      {"file": "phantom:shepp-logan:32", "tf": {"points": [{"value": 0, "rgba": [1, 0, 0, 0.1]}]}, "orient": "volume",
       "transform": {"translate_mm": [10, 20, 30], "rotate_deg": [0, 90, 0], "scale": 2}},
      {"file": "/abs/b.nrrd", "tf": "tf.json", "transform": {"matrix": [[1,0,0,5],[0,1,0,6],[0,0,1,7],[0,0,0,1]]}}
    ],
    "lights": [{"direction": [0, 0, 1]}],
    "camera": {"azimuth_deg": 30, "elevation_deg": -10, "distance_mm": 500, "fov_deg": 40, "size": [64, 48]},
    "display": "small.json"
  })", "s.json");
  ASSERT_EQ(d.volumes.size(), 3u);
  EXPECT_EQ(d.volumes[0].file, "a.nii");
  EXPECT_EQ(d.volumes[0].tf, "ct-bone");
  EXPECT_EQ(d.volumes[0].orient, "patient");
  EXPECT_EQ(d.volumes[0].transform, glm::dmat4(1.0));
  EXPECT_TRUE(d.volumes[1].tfInline.has_value());
  EXPECT_EQ(d.volumes[1].orient, "volume");
  // T Ry(90) S(2): the point (1, 0, 0) -> (0, 0, -2) + (10, 20, 30).
  glm::dvec4 p = d.volumes[1].transform * glm::dvec4(1, 0, 0, 1);
  EXPECT_NEAR(p.x, 10.0, 1e-12);
  EXPECT_NEAR(p.y, 20.0, 1e-12);
  EXPECT_NEAR(p.z, 28.0, 1e-12);
  glm::dvec4 q = d.volumes[2].transform * glm::dvec4(1, 1, 1, 1);
  EXPECT_EQ(q, glm::dvec4(6, 7, 8, 1));
  EXPECT_EQ(*d.lightDirection, glm::dvec3(0, 0, 1));
  EXPECT_EQ(*d.camera.azimuthDeg, 30.0);
  EXPECT_EQ(*d.camera.size, std::make_pair(64, 48));
  EXPECT_EQ(*d.display, "small.json");
  EXPECT_EQ(resolveScenePath("a.nii", "/x/y/s.json"), "/x/y/a.nii");
  EXPECT_EQ(resolveScenePath("/abs/b.nrrd", "/x/y/s.json"), "/abs/b.nrrd");
  EXPECT_EQ(resolveScenePath("default", "/x/y/s.json"), "default");
  EXPECT_EQ(resolveScenePath("phantom:shepp-logan:8", "/x/s.json"), "phantom:shepp-logan:8");
}

TEST(SceneDescription, ParsesSectionsAndMeshes) {
  SceneDescription d = parseSceneDescription(R"({
    "volumes": [{"file": "a.nii", "tf": "ct-bone"}],
    "sections": [{"point_mm": [1, 2, 3], "normal": [0, 0, 2]},
                 {"point_mm": [0, 0, 0], "normal": [1, 0, 0], "window": "ct-lung"},
                 {"point_mm": [0, 0, 0], "normal": [0, 1, 0], "window": [400, 40]}],
    "section_cutaway": true,
    "meshes": [{"file": "skull.ply", "transform": {"translate_mm": [0, 5, 0]}, "colour": [0.5, 0.25, 1]},
               {"file": "b.stl"}]
  })", "s.json");
  ASSERT_EQ(d.sections.size(), 3u);
  EXPECT_EQ(d.sections[0].pointMm, glm::dvec3(1, 2, 3));
  EXPECT_EQ(d.sections[0].normal, glm::dvec3(0, 0, 2));
  EXPECT_EQ(d.sections[0].windowPreset, "grey");
  EXPECT_EQ(d.sections[1].windowPreset, "ct-lung");
  EXPECT_EQ(*d.sections[2].window, std::make_pair(400.0, 40.0));
  EXPECT_TRUE(d.sectionCutaway);
  ASSERT_EQ(d.meshes.size(), 2u);
  EXPECT_EQ(d.meshes[0].file, "skull.ply");
  EXPECT_EQ(glm::dvec3(d.meshes[0].transform[3]), glm::dvec3(0, 5, 0));
  EXPECT_EQ(*d.meshes[0].colour, glm::dvec3(0.5, 0.25, 1));
  EXPECT_FALSE(d.meshes[1].colour.has_value());
}

TEST(SceneDescription, RotationOrderIsXThenYThenZ) {
  SceneDescription d = parseSceneDescription(
      R"({"volumes": [{"file": "a", "tf": "b", "transform": {"rotate_deg": [90, 90, 0]}}]})", "s.json");
  // Rx(90) takes +y to +z, then Ry(90) takes +z to +x.
  glm::dvec4 p = d.volumes[0].transform * glm::dvec4(0, 1, 0, 0);
  EXPECT_NEAR(p.x, 1.0, 1e-12);
  EXPECT_NEAR(p.y, 0.0, 1e-12);
  EXPECT_NEAR(p.z, 0.0, 1e-12);
}

TEST(SceneDescription, MalformedFilesAreRefusedNamingFileAndField) {
  struct Case {
    const char* text;
    const char* field;
  };
  const Case cases[] = {
      {"", "not valid JSON"},
      {"{", "not valid JSON"},
      {"[]", "(top level)"},
      {"{}", "volumes"},
      {R"({"volumes": []})", "volumes"},
      {R"({"volumes": {}})", "volumes"},
      {R"({"volumes": [1]})", "volumes[0]"},
      {R"({"volumes": [{"tf": "x"}]})", "volumes[0].file"},
      {R"({"volumes": [{"file": 3, "tf": "x"}]})", "volumes[0].file"},
      {R"({"volumes": [{"file": "", "tf": "x"}]})", "volumes[0].file"},
      {R"({"volumes": [{"file": "a"}]})", "volumes[0].tf"},
      {R"({"volumes": [{"file": "a", "tf": 7}]})", "volumes[0].tf"},
      {R"({"volumes": [{"file": "a", "tf": "x", "colour": 1}]})", "volumes[0].colour"},
      {R"({"volumes": [{"file": "a", "tf": "x", "orient": "sideways"}]})", "volumes[0].orient"},
      {R"({"volumes": [{"file": "a", "tf": "x", "transform": 1}]})", "volumes[0].transform"},
      {R"({"volumes": [{"file": "a", "tf": "x", "transform": {"move": 1}}]})", "volumes[0].transform.move"},
      {R"({"volumes": [{"file": "a", "tf": "x", "transform": {"translate_mm": [1, 2]}}]})",
       "volumes[0].transform.translate_mm"},
      {R"({"volumes": [{"file": "a", "tf": "x", "transform": {"translate_mm": [1, "2", 3]}}]})",
       "volumes[0].transform.translate_mm[1]"},
      {R"({"volumes": [{"file": "a", "tf": "x", "transform": {"rotate_deg": [1e999, 0, 0]}}]})", "not valid JSON"},
      {R"({"volumes": [{"file": "a", "tf": "x", "transform": {"scale": 0}}]})", "volumes[0].transform.scale"},
      {R"({"volumes": [{"file": "a", "tf": "x", "transform": {"scale": [1, -1, 1]}}]})", "volumes[0].transform.scale"},
      {R"({"volumes": [{"file": "a", "tf": "x", "transform": {"matrix": [[1,0,0,0]]}}]})",
       "volumes[0].transform.matrix"},
      {R"({"volumes": [{"file": "a", "tf": "x", "transform": {"matrix": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[1,0,0,1]]}}]})",
       "volumes[0].transform.matrix"},
      {R"({"volumes": [{"file": "a", "tf": "x", "transform": {"matrix": [[0,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}}]})",
       "volumes[0].transform.matrix"},
      {R"({"volumes": [{"file": "a", "tf": "x", "transform": {"matrix": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]],
           "scale": 2}}]})", "volumes[0].transform.matrix"},
      {R"({"volumes": [{"file": "a", "tf": "x"}], "lights": {}})", "lights"},
      {R"({"volumes": [{"file": "a", "tf": "x"}], "lights": [{"direction": [0,0,1]}, {"direction": [1,0,0]}]})",
       "lights"},
      {R"({"volumes": [{"file": "a", "tf": "x"}], "lights": [{"direction": [0,0,0]}]})", "lights[0].direction"},
      {R"({"volumes": [{"file": "a", "tf": "x"}], "lights": [{"colour": [1,1,1]}]})", "lights[0].colour"},
      {R"({"volumes": [{"file": "a", "tf": "x"}], "camera": []})", "camera"},
      {R"({"volumes": [{"file": "a", "tf": "x"}], "camera": {"fov_deg": 180}})", "camera.fov_deg"},
      {R"({"volumes": [{"file": "a", "tf": "x"}], "camera": {"distance_mm": -1}})", "camera.distance_mm"},
      {R"({"volumes": [{"file": "a", "tf": "x"}], "camera": {"size": [0, 10]}})", "camera.size"},
      {R"({"volumes": [{"file": "a", "tf": "x"}], "camera": {"size": [10.5, 10]}})", "camera.size"},
      {R"({"volumes": [{"file": "a", "tf": "x"}], "camera": {"zoom": 2}})", "camera.zoom"},
      {R"({"volumes": [{"file": "a", "tf": "x"}], "display": 3})", "display"},
      {R"({"volumes": [{"file": "a", "tf": "x"}], "meshes": {}})", "meshes"},
      {R"({"volumes": [{"file": "a", "tf": "x"}], "meshes": [{"colour": [1, 1, 1]}]})", "meshes[0].file"},
      {R"({"volumes": [{"file": "a", "tf": "x"}], "meshes": [{"file": "m.obj", "colour": [2, 1, 1]}]})",
       "meshes[0].colour"},
      {R"({"volumes": [{"file": "a", "tf": "x"}], "meshes": [{"file": "m.obj", "transform": {"scale": -1}}]})",
       "meshes[0].transform.scale"},
      {R"({"volumes": [{"file": "a", "tf": "x"}], "meshes": [{"file": "m.obj", "shiny": true}]})", "meshes[0].shiny"},
      {R"({"volumes": [{"file": "a", "tf": "x"}], "sections": 1})", "sections"},
      {R"({"volumes": [{"file": "a", "tf": "x"}], "sections": [{"normal": [0, 0, 1]}]})", "sections[0].point_mm"},
      {R"({"volumes": [{"file": "a", "tf": "x"}], "sections": [{"point_mm": [0, 0, 0]}]})", "sections[0].normal"},
      {R"({"volumes": [{"file": "a", "tf": "x"}], "sections": [{"point_mm": [0, 0, 0], "normal": [0, 0, 0]}]})",
       "sections[0].normal"},
      {R"({"volumes": [{"file": "a", "tf": "x"}], "sections": [{"point_mm": [0, 0, 0], "normal": [0, 0, 1],
           "window": "ct-nothing"}]})", "sections[0].window"},
      {R"({"volumes": [{"file": "a", "tf": "x"}], "sections": [{"point_mm": [0, 0, 0], "normal": [0, 0, 1],
           "window": [0, 40]}]})", "sections[0].window[0]"},
      {R"({"volumes": [{"file": "a", "tf": "x"}], "section_cutaway": 1})", "section_cutaway"},
      {R"({"volumes": [{"file": "a", "tf": "x"}], "section_cutaway": true})", "section_cutaway"},
      {R"({"volumes": [{"file": "a", "tf": "x"}], "title": "x"})", "title"},
  };
  for (const Case& c : cases) {
    try {
      parseSceneDescription(c.text, "my-scene.json");
      ADD_FAILURE() << "accepted: " << c.text;
    } catch (const InputError& e) {
      std::string m = e.what();
      EXPECT_EQ(m.rfind("my-scene.json: ", 0), 0u) << m;
      EXPECT_NE(m.find(c.field), std::string::npos) << c.text << " -> " << m;
    }
  }
}

TEST(SceneDescription, MissingFileIsNamed) {
  try {
    loadSceneDescription("/no/such/scene.json");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/no/such/scene.json"), std::string::npos);
  }
}
