#pragma once
// The simulated camera of section 2.4: a fixed pinhole (eq 6 through core's PerspectiveCamera)
// with optional radial-tangential lens distortion. It is the plant's truth: controllers never
// see its parameters.
//
// Pixel convention (OpenCV's and ViSP's): u to the right, v down, the centre of pixel (i, j)
// (column i, row j) at (u, v) = (i, j).

#include <deformservo/core/types.hpp>
#include <deformservo/model/camera.hpp>

namespace deformservo {

struct CameraIntrinsics {
  double fx = 800.0;  ///< px per unit normalised coordinate
  double fy = 800.0;  ///< px
  double cx = 319.5;  ///< px, principal point
  double cy = 239.5;  ///< px
  int width = 640;    ///< px
  int height = 480;   ///< px
  /// Throws std::invalid_argument naming the field.
  void validate() const;
};

/// OpenCV's radial-tangential (Brown-Conrady) model on normalised coordinates (x, y) = (X/Z, Y/Z):
/// x_d = x (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2), y_d likewise.
struct Distortion {
  double k1 = 0.0, k2 = 0.0, p1 = 0.0, p2 = 0.0, k3 = 0.0;
  bool isZero() const { return k1 == 0 && k2 == 0 && p1 == 0 && p2 == 0 && k3 == 0; }
  void validate() const;
};

/// World-to-camera transform: r_c = R_cw r + t_cw (m), optical axis +z_c, image v along +y_c.
struct CameraPose {
  Mat3 R_cw = Mat3::Identity();
  Vec3 t_cw = Vec3::Zero();
  /// Camera at `eye` (m, world) looking at `target`, image "up" close to `up` (as
  /// PerspectiveCamera::lookAt).
  static CameraPose lookAt(const Vec3& eye, const Vec3& target, const Vec3& up);
  void validate() const;
};

class PinholeCamera {
 public:
  /// Throws std::invalid_argument on invalid intrinsics, distortion or pose.
  PinholeCamera(CameraIntrinsics intrinsics = {}, Distortion distortion = {}, CameraPose pose = {});

  const CameraIntrinsics& intrinsics() const { return K_; }
  const Distortion& distortion() const { return dist_; }
  const CameraPose& pose() const { return pose_; }
  /// The undistorted projection of eqs 6-8 (3x4 M = K [R t], pixels from metres).
  const PerspectiveCamera& perspective() const { return persp_; }
  /// The same camera seen from another pose.
  PinholeCamera withPose(const CameraPose& pose) const;

  /// Depth z (m) of a world point along the optical axis (eq 7).
  double depth(const Vec3& r) const { return persp_.depth(r); }
  /// Pixel of a world point, distortion included. Returns false (pixel untouched) when the
  /// point is not in front of the camera (z <= min_depth).
  bool project(const Vec3& r, Vec2& pixel, double min_depth = 1e-6) const;
  /// Pixel radius of a sphere or a fronto-parallel disc of radius `radius` (m) at depth z (m):
  /// radius * sqrt(fx fy) / z.
  double radiusInPixels(double radius, double z) const;
  bool inImage(const Vec2& pixel, double margin = 0.0) const;

  /// Normalised coordinates -> distorted normalised coordinates (the model above).
  Vec2 distortNormalized(const Vec2& xn) const;
  /// Inverse of distortNormalized by fixed-point iteration (OpenCV's undistortPoints scheme),
  /// refined by Newton steps; exact to ~1e-12 within the image for moderate distortion.
  Vec2 undistortNormalized(const Vec2& xd) const;
  /// Ideal (undistorted) pixel -> distorted pixel, and back.
  Vec2 distortPixel(const Vec2& ideal) const;
  Vec2 undistortPixel(const Vec2& distorted) const;

 private:
  CameraIntrinsics K_;
  Distortion dist_;
  CameraPose pose_;
  PerspectiveCamera persp_;
};

/// The renderer's camera of a rig: its intrinsics, image size and look-at pose, with its lens
/// distortion when with_distortion (else none: the images agree with eq 6's projection).
PinholeCamera pinholeCamera(const CameraRig& rig, bool with_distortion = false);

}  // namespace deformservo
