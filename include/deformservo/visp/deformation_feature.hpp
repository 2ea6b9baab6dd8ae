#pragma once
// Common base of the deformation features as ViSP visual features (vpBasicFeature): value and
// dy/ds come from the core feature (deformservo/features/feature.hpp); the interaction matrix is
// the deformation Jacobian dy/ds * J-hat_s of eq 19, returned h x 6 as vpServo requires.

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <visp3/core/vpColor.h>
#include <visp3/core/vpImage.h>
#include <visp3/core/vpMatrix.h>
#include <visp3/visual_features/vpBasicFeature.h>

#include <deformservo/features/feature.hpp>

namespace deformservo::visp {

/// Rows of this feature's markers in a point Jacobian: 2m x 3 (px/m, end-effector translation)
/// or 2m x 6 (px/m and px/rad, end-effector twist); at most 3 markers.
using MarkerJacobian = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 6, 6>;

/**
 * Base of FeatureMarkerPoint, FeatureLineAngle and FeatureCurvature: a vpBasicFeature whose
 * state s is the deformation feature y_j (h_j rows) computed by a core Feature from the pixels
 * of its m markers, and whose interaction matrix is L = dy_j/ds * J-hat_s (h_j x 6). J-hat_s
 * (2m x 3 or 2m x 6) comes from a deformservo estimator or from the user; with 3 columns the
 * columns 4-6 of L are zero (use DeformationServo, which maps only the translational columns).
 *
 * Not for direct use: construct one of the three subclasses. The example of FeatureLineAngle
 * shows the whole cycle.
 */
class DeformationFeature : public vpBasicFeature {
 public:
  ~DeformationFeature() override = default;

  /// Sets J-hat_s for this feature's markers, rows in marker order (the order of buildFrom):
  /// 2m x 3 (px/m) or 2m x 6 (px/m, px/rad). Throws vpFeatureException on other sizes or
  /// non-finite entries.
  void setPointJacobian(const Eigen::Ref<const Eigen::MatrixXd>& Js);
  /// Reads the pixels of this feature's markers (ids given at construction) from the stacked
  /// pixels s (2k, px, marker i at rows 2i, 2i+1) and their rows of the stacked point Jacobian
  /// Js (2k x 3 or 2k x 6), e.g. an estimator's pointJacobian(). Throws vpFeatureException
  /// when an id is outside the stack or the sizes disagree.
  void buildFrom(const Eigen::Ref<const VecX>& s, const Eigen::Ref<const Eigen::MatrixXd>& Js);
  /// Reads only the pixels of this feature's markers from s (2k, px).
  void buildFrom(const Eigen::Ref<const VecX>& s);

  /// vpBasicFeature contract.
  /// L (rows selected by `select`, 6 columns): dy/ds * J-hat_s. Throws vpFeatureException
  /// (notInitializedError) when no pixels or no point Jacobian were set, e.g. on a desired
  /// feature made by vpServo::addFeature(s): use the CURRENT interaction type.
  vpMatrix interaction(unsigned int select = FEATURE_ALL) override;
  /// s - s* for the selected rows, angle rows wrapped into (-pi, pi]. Throws
  /// vpFeatureException (badErrorVectorError) if s_star is not a feature of the same kind.
  vpColVector error(const vpBasicFeature& s_star, unsigned int select = FEATURE_ALL) override;
  /// Back to the state of a freshly constructed feature: zero pixels, value and Jacobian; the
  /// kind (markers, angle reference, curvature sign) is kept. vpServo calls this on the
  /// desired feature it makes with duplicate() (so s* = 0).
  void init() override;
  /// Prints the feature's name and its selected values on std::cout, one line.
  void print(unsigned int select = FEATURE_ALL) const override;
  /// Draws the feature over I through the display attached to it (vpDisplay: a window, or a
  /// RasterDisplay without one): a cross on each marker joined by lines in marker order. cam is
  /// unused because the feature lives in pixels.
  void display(const vpCameraParameters& cam, const vpImage<unsigned char>& I,
               const vpColor& color = vpColor::green, unsigned int thickness = 1) const override;
  void display(const vpCameraParameters& cam, const vpImage<vpRGBa>& I,
               const vpColor& color = vpColor::green, unsigned int thickness = 1) const override;
  DeformationFeature* duplicate() const override = 0;

  /// The core feature that computes y and dy/ds over the local pixel vector (markers 0..m-1).
  const Feature& coreFeature() const { return *core_; }
  /// Marker ids in the stacked pixel vector, in buildFrom order.
  const std::vector<int>& markers() const { return ids_; }
  /// Name with the stacked marker ids, e.g. "line_angle(0,2,vertical)".
  std::string name() const;
  /// Pixels of the markers (2m, px) as last built.
  const VecX& pixels() const { return pixels_; }
  /// J-hat_s rows as last set (2m x 3 or 2m x 6); 0 columns before any set.
  const MarkerJacobian& pointJacobian() const { return Js_; }
  /// dy/ds at the current pixels (h x 2m), from the core feature.
  const LocalJacobian& featureJacobian() const { return dyds_; }
  /// Whether row r of the state is an angle (rad), wrapped in error().
  bool isAngle(unsigned int r) const { return core_->isAngle(static_cast<int>(r)); }

 protected:
  /// core: the feature over local markers 0..m-1; ids: the stacked marker ids.
  DeformationFeature(const Feature& core, std::vector<int> ids, std::string kind);
  DeformationFeature(const DeformationFeature& other);
  DeformationFeature& operator=(const DeformationFeature& other);

  /// Sets the local pixels (2m, px) and recomputes s and dy/ds through the core feature.
  void setPixels(const Eigen::Ref<const VecX>& pixels);
  /// Names of the state rows in print(), e.g. {"u", "v"}.
  virtual std::vector<std::string> coordinateNames() const = 0;
  /// Extra words of name() after the ids, e.g. "vertical"; empty for none.
  virtual std::string qualifier() const { return {}; }

 private:
  template <class Pixel>
  void draw(const vpImage<Pixel>& I, const vpColor& color, unsigned int thickness) const;
  [[noreturn]] void fail(int code, const std::string& what) const;

  std::unique_ptr<Feature> core_;
  std::vector<int> ids_;
  std::string kind_;
  VecX pixels_;
  LocalValue y_;
  LocalJacobian dyds_;
  MarkerJacobian Js_;
};

/// ViSP's conversion from Eigen: a copy into a vpMatrix of the same size.
vpMatrix toVpMatrix(const Eigen::Ref<const Eigen::MatrixXd>& m);
/// A vpColVector's entries as an Eigen vector.
VecX toEigen(const vpColVector& v);

}  // namespace deformservo::visp
