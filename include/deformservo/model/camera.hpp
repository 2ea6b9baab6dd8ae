#pragma once
// Perspective camera of eqs 6-9: the projection matrix M = [G b; g3^T b] (3x4, pixels from metres).

#include <vector>

#include <deformservo/core/types.hpp>

namespace deformservo {

/// A fixed pinhole camera. The controllers never see it: it is the truth of the analytic plant.
class PerspectiveCamera {
 public:
  /// M: 3x4 perspective projection matrix (eq 8), world metres -> homogeneous pixels.
  /// Throws std::invalid_argument unless M has rank 3 and finite entries.
  explicit PerspectiveCamera(const Mat34& M);

  /// Camera from intrinsics (fx, fy, cx, cy in pixels) and pose: R_cw (3x3), t_cw (m) map world
  /// points into the camera frame, r_c = R_cw r + t_cw, with the optical axis along +z_c.
  static PerspectiveCamera fromIntrinsics(double fx, double fy, double cx, double cy,
                                          const Mat3& R_cw, const Vec3& t_cw);

  /// Camera at `eye` looking at `target`, image "up" close to -`up` (image v grows downwards).
  static PerspectiveCamera lookAt(double fx, double fy, double cx, double cy, const Vec3& eye,
                                  const Vec3& target, const Vec3& up);

  const Mat34& M() const { return M_; }
  /// G (2x3): the first two rows of M's left block (eq 16).
  Mat23 G() const { return M_.block<2, 3>(0, 0); }
  /// b (2): the first two entries of M's last column.
  Vec2 b() const { return M_.block<2, 1>(0, 3); }
  /// g3 (3): the depth row (eq 7).
  Vec3 g3() const { return M_.block<1, 3>(2, 0).transpose(); }
  /// Scalar depth offset b of eq 7.
  double b3() const { return M_(2, 3); }

  /// Depth z of a world point (eq 7), in M's units (metres for a metric M).
  double depth(const Vec3& r) const { return g3().dot(r) + b3(); }
  /// Pixel s = (G r + b) / z (eq 6).
  Vec2 project(const Vec3& r) const;

 private:
  Mat34 M_;
};

/// The one description of a camera: intrinsics (px), image size, a look-at pose (m, world),
/// lens distortion and frame rate. Scene files (config::CameraRigSpec), the analytic scenes and
/// the renderer (pinholeCamera in camera/pinhole_camera.hpp) all use it.
struct CameraRig {
  double fx = 600.0, fy = 600.0, cx = 320.0, cy = 240.0;  ///< px
  int width = 640, height = 480;                          ///< px
  Vec3 eye = Vec3::Zero();                                ///< world (m)
  Vec3 target = Vec3::Zero();                             ///< world (m)
  Vec3 up{0.0, 0.0, 1.0};
  std::vector<double> distortion;  ///< empty or (k1, k2, p1, p2, k3), OpenCV's model
  double frame_rate = 30.0;        ///< Hz, frames seen by the tracker (the paper's C210)
  /// The 3x4 pinhole projection of eq 6 (distortion is not part of it).
  PerspectiveCamera camera() const {
    return PerspectiveCamera::lookAt(fx, fy, cx, cy, eye, target, up);
  }
};

}  // namespace deformservo
