#pragma once
// Deformation features y(s) (eq 17) and their stack: value, error and dy/ds.

#include <memory>
#include <string>
#include <vector>

#include <deformservo/core/types.hpp>
#include <deformservo/features/geometry.hpp>

namespace deformservo {

/// dy_j/ds restricted to a feature's own markers: h_j x 2 m_j (h_j <= 2, m_j <= 3), columns
/// in the order of markers(). Fixed maximum size: filling it never allocates.
using LocalJacobian = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 2, 6>;
using LocalValue = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 2, 1>;

/// One feature of the deformation vector y. Implementations are immutable after construction.
class Feature {
 public:
  virtual ~Feature() = default;
  /// Rows h_j this feature adds to y.
  virtual int dimension() const = 0;
  /// Marker ids it reads, in the column order of its local Jacobian.
  virtual const std::vector<int>& markers() const = 0;
  /// Whether coordinate r is an angle (its error is wrapped into (-pi, pi]).
  virtual bool isAngle(int r) const = 0;
  /// Its type's name in the feature registry (features/registry.hpp), e.g. "angle".
  virtual const char* type() const = 0;
  /// Short name for logs and plots, e.g. "angle(1,2,vertical)".
  virtual std::string name() const = 0;
  /// Name of coordinate r of y_j for legends and summary.json: "u(3)", "v(3)" (a marker's
  /// pixel), "theta(1,2)" (a line angle), "kappa(0,1,2)" (a curvature).
  virtual std::string coordinateName(int r) const = 0;
  /// Unit of coordinate r: "px", "rad", or "" (dimensionless).
  virtual const char* unit(int r) const = 0;
  /// y_j and dy_j/ds from the stacked pixels s (2k, px). jac may be null.
  virtual void evaluate(const Eigen::Ref<const VecX>& s, LocalValue& y,
                        LocalJacobian* jac) const = 0;
  virtual std::unique_ptr<Feature> clone() const = 0;
  /// Its option values, one per option of its registry entry and in that order (e.g.
  /// {"vertical"}): findFeature(type()).make(ids, options()) is this feature over other ids.
  virtual std::vector<std::string> options() const { return {}; }
};

/// y = s_i (eq 42), px; h = 2.
class PointFeature final : public Feature {
 public:
  explicit PointFeature(int marker);
  const char* type() const override { return "point"; }
  int dimension() const override { return 2; }
  const std::vector<int>& markers() const override { return markers_; }
  bool isAngle(int) const override { return false; }
  std::string name() const override;
  std::string coordinateName(int r) const override;
  const char* unit(int) const override { return "px"; }
  void evaluate(const Eigen::Ref<const VecX>& s, LocalValue& y, LocalJacobian* jac) const override;
  std::unique_ptr<Feature> clone() const override { return std::make_unique<PointFeature>(*this); }

 private:
  std::vector<int> markers_;
};

/// Angle of the line from marker a to marker b (rad), see lineAngle(); h = 1.
class LineAngleFeature final : public Feature {
 public:
  LineAngleFeature(int a, int b, AngleReference ref);
  const char* type() const override { return "angle"; }
  int dimension() const override { return 1; }
  const std::vector<int>& markers() const override { return markers_; }
  bool isAngle(int) const override { return true; }
  std::string name() const override;
  std::string coordinateName(int r) const override;
  const char* unit(int) const override { return "rad"; }
  AngleReference reference() const { return ref_; }
  std::vector<std::string> options() const override;
  void evaluate(const Eigen::Ref<const VecX>& s, LocalValue& y, LocalJacobian* jac) const override;
  std::unique_ptr<Feature> clone() const override {
    return std::make_unique<LineAngleFeature>(*this);
  }

 private:
  std::vector<int> markers_;
  AngleReference ref_;
};

/// Normalised quasi-curvature through markers s1, s2, s3 (eq 63 row 1), see curvature(); h = 1.
class CurvatureFeature final : public Feature {
 public:
  CurvatureFeature(int m1, int m2, int m3, CurvatureSign sign);
  const char* type() const override { return "curvature"; }
  int dimension() const override { return 1; }
  const std::vector<int>& markers() const override { return markers_; }
  bool isAngle(int) const override { return false; }
  std::string name() const override;
  std::string coordinateName(int r) const override;
  const char* unit(int) const override { return ""; }
  CurvatureSign sign() const { return sign_; }
  std::vector<std::string> options() const override;
  void evaluate(const Eigen::Ref<const VecX>& s, LocalValue& y, LocalJacobian* jac) const override;
  std::unique_ptr<Feature> clone() const override {
    return std::make_unique<CurvatureFeature>(*this);
  }

 private:
  std::vector<int> markers_;
  CurvatureSign sign_;
};

/// A stack of features of any types over k markers, sharing markers freely (Fig 6a: curvature
/// + angle over 3 markers; Fig 6b: three angles over 6). Cost of every call is linear in the
/// number of features; nothing allocates after construction except dyds() into a new matrix.
class FeatureStack {
 public:
  /// k: number of markers in s.
  explicit FeatureStack(int marker_count);
  FeatureStack(const FeatureStack& other);
  FeatureStack& operator=(const FeatureStack& other);
  FeatureStack(FeatureStack&&) noexcept = default;
  FeatureStack& operator=(FeatureStack&&) noexcept = default;
  ~FeatureStack() = default;

  /// Appends a feature; throws std::invalid_argument if it reads a marker id outside [0, k).
  FeatureStack& add(std::unique_ptr<Feature> f);
  template <typename F, typename... Args>
  FeatureStack& emplace(Args&&... args) {
    return add(std::make_unique<F>(std::forward<Args>(args)...));
  }

  int markerCount() const { return k_; }
  /// h: total rows of y.
  int dimension() const { return h_; }
  int featureCount() const { return static_cast<int>(features_.size()); }
  const Feature& feature(int j) const { return *features_[j]; }
  /// First row of feature j in y.
  int row(int j) const { return rows_[j]; }
  bool isAngle(int r) const { return angle_[r] != 0; }
  /// Name and unit of row r of y (Feature::coordinateName, Feature::unit).
  std::string coordinateName(int r) const;
  const char* unit(int r) const;

  /// y(s) (h), s is 2k pixels. Throws std::invalid_argument on a size mismatch.
  void value(const Eigen::Ref<const VecX>& s, Eigen::Ref<VecX> y) const;
  VecX value(const Eigen::Ref<const VecX>& s) const;
  /// dy = y - y_star with angle rows wrapped into (-pi, pi].
  void error(const Eigen::Ref<const VecX>& y, const Eigen::Ref<const VecX>& y_star,
             Eigen::Ref<VecX> dy) const;
  /// Dense dy/ds (h x 2k, eq 19's first factor).
  void dyds(const Eigen::Ref<const VecX>& s, Eigen::Ref<MatX> out) const;
  MatX dyds(const Eigen::Ref<const VecX>& s) const;
  /// y(s) and J = dy/ds * Js (h x 3, eq 19 / 32) touching only the used rows of Js (2k x 3).
  void evaluate(const Eigen::Ref<const VecX>& s, const Eigen::Ref<const PointJacobian>& Js,
                Eigen::Ref<VecX> y, Eigen::Ref<DeformationJacobian> J) const;
  /// Deformation flow ydot = dy/ds * sdot (h) from the optical flow sdot (2k), sparse.
  void flow(const Eigen::Ref<const VecX>& s, const Eigen::Ref<const VecX>& sdot,
            Eigen::Ref<VecX> ydot) const;

 private:
  void checkSize(Eigen::Index s_size, const char* where) const;

  int k_;
  int h_ = 0;
  std::vector<std::unique_ptr<Feature>> features_;
  std::vector<int> rows_;
  std::vector<std::uint8_t> angle_;
};

}  // namespace deformservo
