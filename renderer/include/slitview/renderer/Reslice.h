// Multiplanar reformatting: a volume resampled on a plane, in mm, with the
// patient orientation of the image edges (`slitview slice`, docs/slice.md).
//
// Frames: the plane is given in the volume's own mm frame (Volume.h: voxel
// (i, j, k) centred at ((i + 0.5) sx, (j + 0.5) sy, (k + 0.5) sz)) or in the
// patient frame (originMm + direction * ((i, j, k) * spacing)); toVolumeFrame
// converts the latter.
//
// Image axes: pixel (c, r) (row 0 at the top) is centred at
//   pixel00 + c su u + r sv v,
// u to the right, v down, with u x v = n: the image shows the plane as seen
// looking along its normal. v is the plane's projection of the volume's -k
// axis (head up for the usual axial stacks) unless the plane is within
// about 18 degrees of the i-j plane (|n.k| > 0.95), where v is the
// projection of +j (so an axial plane through the voxel centres of slice k
// with n = +k shows voxel (c, r, k) at pixel (c, r)); u = v x n.
// The grid always has the plane point P at a pixel centre. Without a size
// it spans the pixel centres c su, r sv (integers c, r, relative to P) that
// lie within the projection of the volume box onto the plane.
//
// Values: trilinear with clamp to the edge cells (Volume::sampleTrilinear),
// except that continuous voxel coordinates within 1e-6 of an integer are
// snapped to it, so a grid through voxel centres reproduces the voxels
// exactly. Pixels whose centres lie outside the volume box are NaN.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <utility>

#include <glm/glm.hpp>

#include "slitview/renderer/Image.h"
#include "slitview/renderer/Volume.h"

namespace slitview {

struct Plane {
  glm::dvec3 pointMm{0.0};
  glm::dvec3 normal{0.0, 0.0, 1.0};  // any length > 0
};

// A plane given in the patient frame, in the volume's own mm frame. Throws
// SettingsError when the normal has zero length.
Plane toVolumeFrame(const Volume& volume, const Plane& patientPlane);
// A point / a direction of the volume frame in the patient frame.
glm::dvec3 volumeToPatientPoint(const Volume& volume, const glm::dvec3& pMm);
glm::dvec3 volumeToPatientDirection(const Volume& volume, const glm::dvec3& d);

struct ResliceGrid {
  glm::dvec3 pixel00Mm{0.0};  // centre of pixel (0, 0), volume frame
  glm::dvec3 u{1, 0, 0};      // unit, to the right (columns)
  glm::dvec3 v{0, 1, 0};      // unit, down (rows)
  glm::dvec3 n{0, 0, 1};      // unit normal, u x v
  double spacingUMm = 1.0, spacingVMm = 1.0;
  int width = 0, height = 0;
  glm::dvec3 pixelCentreMm(int c, int r) const {
    return pixel00Mm + (c * spacingUMm) * u + (r * spacingVMm) * v;
  }
};

// The grid for `plane` (volume frame) at the pixel spacings, sized by
// `size` (width, height; P at the centre of pixel (width / 2, height / 2))
// or by the volume box. Throws SettingsError naming `spacingFlag` when a
// spacing is not finite and > 0, or the image would have more than
// maxPixels pixels, `planeFlag` when the normal is zero or the plane misses
// the volume box (with no size given).
ResliceGrid resliceGrid(const Volume& volume, const Plane& plane, double spacingUMm, double spacingVMm,
                        std::optional<std::pair<int, int>> size, std::size_t maxPixels,
                        const std::string& planeFlag = "--plane", const std::string& spacingFlag = "--spacing");

// The trilinear value with near-integer snapping (see above); NaN outside
// the volume box [0, extent] (with a tolerance of 1e-9 mm).
double resliceSample(const Volume& volume, const glm::dvec3& pMm);

// The data values on the grid (NaN outside the box), row 0 at the top.
ImageGray reslice(const Volume& volume, const ResliceGrid& grid);

// Patient-orientation letters for a direction of the volume frame, in the
// volume's patient frame: the letters of the components with |c| >= 0.25
// of the unit patient vector, largest first ("L", "PS", ...). nullopt
// when the frame's letters are not known (see patientAxisLetters).
std::optional<std::string> orientationLabel(const Volume& volume, const glm::dvec3& directionVolumeFrame);
// The letters of the +x, +y, +z patient axes for the volume's frame: LPS
// (DICOM, MetaImage, NRRD "left-posterior-superior"), RAS (NIfTI, NRRD
// "right-anterior-superior"), LAS (NRRD); nullopt for raw files and
// phantoms (no patient orientation) and any other frame.
std::optional<std::array<char, 3>> patientAxisLetters(const Volume& volume);

}  // namespace slitview
