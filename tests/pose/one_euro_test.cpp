// One-Euro filter and landmark smoothing against hand-computed values and behaviour: a constant
// stays constant, a step is approached monotonically, a higher beta lags less on a ramp, reset()
// forgets, object-size scaling makes smoothing scale invariant; YAML options and their errors.
//
// Hand computation (min_cutoff 1 Hz, derivative cutoff 1 Hz, samples 0 then 1 at 0.1 s):
// te = 0.1 s, tau = 1/(2π) s, alpha = 1/(1 + tau/te) = 0.3858695. With beta 1: speed 10/s,
// smoothed 0.3858695·10 = 3.858695, cutoff 4.858695 Hz, alpha = 0.7532575.
#include <gtest/gtest.h>

#include <yaml-cpp/yaml.h>

#include "io/core/error.h"
#include "pose/one_euro.h"

namespace reenact::pose {
namespace {

TEST(OneEuro, TwoSamplesMatchHandComputedAlpha) {
  OneEuroFilter f(OneEuroOptions{1.0, 0.0, 1.0});
  EXPECT_DOUBLE_EQ(f.apply(0.0, 0.0), 0.0);
  EXPECT_NEAR(f.apply(1.0, 0.1), 0.3858695, 1e-7);
  OneEuroFilter g(OneEuroOptions{1.0, 1.0, 1.0});
  g.apply(0.0, 0.0);
  EXPECT_NEAR(g.apply(1.0, 0.1), 0.7532575, 1e-7);
}

TEST(OneEuro, ConstantInputStaysConstant) {
  OneEuroFilter f(landmark_one_euro());
  for (int i = 0; i < 100; ++i) EXPECT_NEAR(f.apply(3.5, i / 30.0), 3.5, 1e-12) << "frame " << i;
}

TEST(OneEuro, StepIsApproachedMonotonically) {
  OneEuroFilter f(OneEuroOptions{1.0, 0.0, 1.0});  // beta 0: a plain low-pass, the slowest case
  for (int i = 0; i < 10; ++i) f.apply(0.0, i / 30.0);
  double last = 0.0;
  for (int i = 10; i < 200; ++i) {
    const double y = f.apply(1.0, i / 30.0);
    EXPECT_GE(y, last) << "frame " << i;
    EXPECT_LE(y, 1.0) << "frame " << i;
    last = y;
  }
  EXPECT_GT(last, 0.999);
}

double ramp_lag(double beta) {
  OneEuroFilter f(OneEuroOptions{1.0, beta, 1.0});
  double y = 0.0, t = 0.0;
  for (int i = 0; i <= 90; ++i) {
    t = i / 30.0;
    y = f.apply(t, t);  // 1 unit per second
  }
  return t - y;
}

TEST(OneEuro, HigherBetaLagsLessOnARamp) {
  const double lag0 = ramp_lag(0.0), lag1 = ramp_lag(1.0);
  // beta 0: steady-state lag = te·(1 − alpha)/alpha = tau = 1/(2π) ≈ 0.16 s; beta 1 doubles the
  // cutoff (speed 1/s) and so halves the lag.
  EXPECT_GT(lag0, 0.1);
  EXPECT_LT(lag1, 0.6 * lag0);
  EXPECT_GT(lag1, 0.0);
}

TEST(OneEuro, ResetForgetsThePast) {
  OneEuroFilter f(world_one_euro());
  for (int i = 0; i < 10; ++i) f.apply(0.0, i / 30.0);
  f.reset();
  EXPECT_DOUBLE_EQ(f.apply(10.0, 0.5), 10.0);  // first sample again passes through
}

TEST(OneEuro, RepeatedTimestampPassesValueThrough) {
  OneEuroFilter f(OneEuroOptions{1.0, 0.0, 1.0});
  f.apply(0.0, 0.0);
  EXPECT_DOUBLE_EQ(f.apply(5.0, 0.0), 5.0);
  EXPECT_NEAR(f.apply(1.0, 0.1), 0.3858695, 1e-7);  // the state was left alone
}

TEST(OneEuro, PresetsAreMediaPipes) {
  const OneEuroOptions l = landmark_one_euro(), a = aux_one_euro(), w = world_one_euro();
  EXPECT_EQ(l.min_cutoff_hz, 0.05);
  EXPECT_EQ(l.beta, 80.0);
  EXPECT_EQ(a.min_cutoff_hz, 0.01);
  EXPECT_EQ(a.beta, 10.0);
  EXPECT_EQ(w.min_cutoff_hz, 0.1);
  EXPECT_EQ(w.beta, 40.0);
  EXPECT_EQ(l.derivative_cutoff_hz, 1.0);
  EXPECT_EQ(a.derivative_cutoff_hz, 1.0);
  EXPECT_EQ(w.derivative_cutoff_hz, 1.0);
}

std::vector<Eigen::Vector3f> scaled(float k, float t) {
  return {Eigen::Vector3f(0, 0, 0) * k, Eigen::Vector3f(10 + t, 20, 1) * k, Eigen::Vector3f(4, 30 - t, 2) * k};
}

TEST(OneEuro, ObjectSizeScalingMakesSmoothingScaleInvariant) {
  LandmarkSmoother small(landmark_one_euro(), ValueScaling::kObjectSize);
  LandmarkSmoother big(landmark_one_euro(), ValueScaling::kObjectSize);
  LandmarkSmoother unscaled(landmark_one_euro(), ValueScaling::kNone);
  float worst = 0.0f, worst_unscaled = 0.0f;
  for (int i = 0; i < 30; ++i) {
    const float t = 0.3f * i;
    const auto a = small.apply(scaled(1, t), i / 30.0);
    const auto b = big.apply(scaled(10, t), i / 30.0);
    const auto c = unscaled.apply(scaled(1, t), i / 30.0);
    for (size_t j = 0; j < a.size(); ++j) {
      worst = std::max(worst, (b[j] / 10 - a[j]).cwiseAbs().maxCoeff());
      worst_unscaled = std::max(worst_unscaled, (c[j] - a[j]).cwiseAbs().maxCoeff());
    }
  }
  EXPECT_LT(worst, 1e-4f);
  EXPECT_GT(worst_unscaled, 0.01f);  // the scaling does change the result
}

TEST(OneEuro, SmootherResetForgetsAndAllowsANewCount) {
  LandmarkSmoother s(world_one_euro(), ValueScaling::kNone);
  s.apply({Eigen::Vector3f(0, 0, 0)}, 0.0);
  s.apply({Eigen::Vector3f(0, 0, 0)}, 1 / 30.0);
  EXPECT_THROW(s.apply({Eigen::Vector3f(1, 1, 1), Eigen::Vector3f(2, 2, 2)}, 2 / 30.0), Error);
  s.reset();
  const auto out = s.apply({Eigen::Vector3f(1, 1, 1), Eigen::Vector3f(2, 2, 2)}, 3 / 30.0);
  EXPECT_EQ(out[1], Eigen::Vector3f(2, 2, 2));
}

TEST(OneEuro, VisibilityLowPassUsesAlphaPointOne) {
  VisibilitySmoother v;
  EXPECT_FLOAT_EQ(v.apply({1.0f})[0], 1.0f);
  EXPECT_NEAR(v.apply({0.0f})[0], 0.9f, 1e-6f);
  EXPECT_NEAR(v.apply({0.0f})[0], 0.81f, 1e-6f);
}

TEST(OneEuro, YamlReadsFieldsAndDefaultsTheRest) {
  const OneEuroOptions o = read_one_euro(YAML::Load("min_cutoff_hz: 0.05\nbeta: 80"), "cpu.yaml:smoothing");
  EXPECT_EQ(o.min_cutoff_hz, 0.05);
  EXPECT_EQ(o.beta, 80.0);
  EXPECT_EQ(o.derivative_cutoff_hz, 1.0);
}

TEST(OneEuro, YamlUnknownKeyIsConfigErrorNamingKey) {
  try {
    read_one_euro(YAML::Load("min_cuttoff_hz: 0.05"), "configs/pose/cpu.yaml:smoothing");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kConfig);
    const std::string what = e.what();
    EXPECT_NE(what.find("unknown key 'min_cuttoff_hz'"), std::string::npos) << what;
    EXPECT_NE(what.find("configs/pose/cpu.yaml:smoothing"), std::string::npos) << what;
  }
}

TEST(OneEuro, YamlNegativeBetaIsConfigErrorNamingField) {
  try {
    read_one_euro(YAML::Load("beta: -1"), "smoothing");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kConfig);
    EXPECT_NE(std::string(e.what()).find("smoothing.beta = -1: must be >= 0"), std::string::npos) << e.what();
  }
}

TEST(OneEuro, ZeroCutoffIsConfigError) {
  try {
    OneEuroOptions{0.0, 1.0, 1.0}.validate();
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kConfig);
    EXPECT_NE(std::string(e.what()).find("one_euro.min_cutoff_hz = 0"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace reenact::pose
