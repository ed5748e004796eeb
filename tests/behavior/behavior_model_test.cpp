// Networks, KL, flow (log-det against a finite-difference Jacobian, exact inverse), dual step,
// model file round trip and its error paths.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <torch/torch.h>

#include <cmath>
#include <fstream>

#include "behavior/behavior_model.h"
#include "behavior/behavior_net.h"
#include "behavior/flow.h"
#include "io/core/error.h"
#include "tests/support/test_support.h"

namespace reenact::behavior {
namespace {

NetworkOptions small_network() {
  NetworkOptions n;
  n.latent_dim = 16;
  n.posture_hidden = {32, 16};
  n.posture_frame_embed = 8;
  return n;
}

FlowOptions small_flow(int blocks = 3) {
  FlowOptions f;
  f.blocks = blocks;
  f.hidden = 32;
  f.hidden_layers = 2;
  return f;
}

// Moves every parameter off its (identity) initialisation, so tests see a non-trivial flow.
void randomize(torch::nn::Module& m, double scale) {
  torch::NoGradGuard no_grad;
  for (auto& p : m.parameters()) p.add_(torch::randn_like(p) * scale);
}

TEST(BehaviorNet, ShapesOfEncodeDecodeAndPostureModel) {
  torch::manual_seed(0);
  BehaviorNet net(small_network());
  PostureModel psi(small_network());
  const torch::Tensor x = torch::randn({4, 51, 51});
  auto [mu, logstd] = net->encode(x.narrow(1, 0, 50));
  EXPECT_EQ(mu.sizes(), (std::vector<int64_t>{4, 16}));
  EXPECT_EQ(logstd.sizes(), (std::vector<int64_t>{4, 16}));
  const torch::Tensor y = net->decode(mu, x.select(1, 0), 50);
  EXPECT_EQ(y.sizes(), (std::vector<int64_t>{4, 50, 51}));
  EXPECT_EQ(psi->forward(mu, torch::tensor({0, 7, 49, 3}, torch::kLong)).sizes(), (std::vector<int64_t>{4, 51}));
  EXPECT_THROW(net->encode(torch::randn({4, 50, 50})), c10::Error);
  EXPECT_THROW(net->decode(torch::randn({4, 15}), x.select(1, 0), 50), c10::Error);
}

TEST(BehaviorNet, DecoderIsResidualAndStartsFromTheGivenPosture) {
  // With the velocity head zeroed the decoder must reproduce its start posture in every frame.
  torch::manual_seed(1);
  BehaviorNet net(small_network());
  torch::NoGradGuard no_grad;
  for (auto& p : net->named_parameters())
    if (p.key().rfind("velocity.", 0) == 0) p.value().zero_();
  const torch::Tensor start = torch::randn({3, 51});
  const torch::Tensor y = net->decode(torch::randn({3, 16}), start, 10);
  EXPECT_TRUE(torch::allclose(y, start.unsqueeze(1).expand({3, 10, 51})));
}

TEST(Kl, MatchesNumericalIntegration) {
  // KL(N(μ,σ²)‖N(0,1)) per dimension by quadrature of q·log(q/p) on a fine grid.
  const std::vector<double> mus{0.0, 1.5, -0.7}, logstds{0.0, -1.2, 0.4};
  const torch::Tensor kl = kl_standard_normal(torch::tensor(mus, torch::kFloat64).unsqueeze(0),
                                              torch::tensor(logstds, torch::kFloat64).unsqueeze(0));
  double expected = 0;
  for (size_t d = 0; d < mus.size(); ++d) {
    const double s = std::exp(logstds[d]);
    const double h = 1e-3;
    for (double x = mus[d] - 12 * s; x < mus[d] + 12 * s; x += h) {
      const double q = std::exp(-0.5 * std::pow((x - mus[d]) / s, 2)) / (s * std::sqrt(2 * M_PI));
      const double p = std::exp(-0.5 * x * x) / std::sqrt(2 * M_PI);
      if (q > 0) expected += q * std::log(q / p) * h;
    }
  }
  EXPECT_NEAR(kl.item<double>(), expected, 1e-4);
  EXPECT_NEAR(kl_standard_normal(torch::zeros({1, 5}), torch::zeros({1, 5})).item<double>(), 0.0, 1e-7);
}

TEST(DualStep, MovesGammaTowardsTheBudget) {
  EXPECT_GT(dual_step(0.5, 150, 100, 1e-3), 0.5);            // KL over budget: constraint weight up
  EXPECT_NEAR(dual_step(0.5, 150, 100, 1e-3), 0.55, 1e-12);  // by η (KL − I_KL)
  EXPECT_LT(dual_step(0.5, 60, 100, 1e-3), 0.5);             // under budget: down
  EXPECT_EQ(dual_step(0.01, 0, 100, 1e-3), 0.0);             // never negative
}

TEST(Flow, LogDetMatchesFiniteDifferenceJacobian) {
  torch::manual_seed(2);
  Flow flow(6, small_flow());
  flow->train();
  flow->forward(torch::randn({32, 6}) * 2 + 1);  // ActNorm's data-dependent init
  randomize(*flow, 0.3);
  for (auto& p : flow->parameters()) p.set_data(p.to(torch::kFloat64));  // buffers (permutations) stay integer
  flow->eval();
  torch::NoGradGuard no_grad;
  const torch::Tensor z = torch::randn({1, 6}, torch::kFloat64);
  const auto [u, logdet] = flow->forward(z);
  torch::Tensor J = torch::zeros({6, 6}, torch::kFloat64);
  const double h = 1e-6;
  for (int i = 0; i < 6; ++i) {
    torch::Tensor dz = torch::zeros({1, 6}, torch::kFloat64);
    dz[0][i] = h;
    J.select(1, i).copy_(((flow->forward(z + dz).first - flow->forward(z - dz).first) / (2 * h)).squeeze(0));
  }
  const double fd = std::log(std::fabs(torch::det(J).item<double>()));
  EXPECT_NEAR(logdet.item<double>(), fd, 1e-6);
  EXPECT_GT(std::fabs(fd), 0.1);  // the flow is not the identity
}

TEST(Flow, InverseRoundTripIsExact) {
  torch::manual_seed(3);
  Flow flow(256, small_flow(8));
  flow->train();
  flow->forward(torch::randn({64, 256}) * 3);
  randomize(*flow, 0.05);
  flow->eval();
  torch::NoGradGuard no_grad;
  const torch::Tensor z = torch::randn({16, 256}) * 3;
  const torch::Tensor back = flow->inverse(flow->forward(z).first);
  EXPECT_LE((back - z).abs().max().item<double>(), 1e-4);
  const torch::Tensor u = torch::randn({16, 256});
  EXPECT_LE((flow->forward(flow->inverse(u)).first - u).abs().max().item<double>(), 1e-4);
}

TEST(Flow, ActNormInitialisesToZeroMeanUnitVariance) {
  torch::manual_seed(4);
  ActNorm norm(8);
  norm->train();
  const torch::Tensor x = torch::randn({500, 8}) * 4 + 3;
  const torch::Tensor y = norm->forward(x).first;
  EXPECT_TRUE(norm->initialized());
  EXPECT_LT(y.mean(0).abs().max().item<double>(), 1e-4);
  EXPECT_LT((y.std(0) - 1).abs().max().item<double>(), 1e-3);
}

BehaviorModel small_model() {
  BehaviorOptions o;
  o.network = small_network();
  o.flow = small_flow();
  return BehaviorModel::create(o, CanonicalOptions{}, 25.0, std::vector<float>(51, 0.1f), std::vector<float>(51, 2.0f),
                               "sources: []\n");
}

TEST(BehaviorModelFile, SaveLoadGivesTheSameOutputs) {
  torch::manual_seed(5);
  BehaviorModel m = small_model();
  m.flow = Flow(16, m.options.flow);
  m.flow->train();
  m.flow->forward(torch::randn({8, 16}));
  randomize(*m.flow, 0.1);
  m.gamma_kl = 0.25;
  m.eval();
  test::TempDir tmp;
  save_behavior_model(m, tmp.file("m.pt"));
  EXPECT_TRUE(test::part_files(tmp.path()).empty());
  BehaviorModel l = load_behavior_model(tmp.file("m.pt"));
  EXPECT_EQ(to_yaml(l.options), to_yaml(m.options));
  EXPECT_EQ(l.mean, m.mean);
  EXPECT_DOUBLE_EQ(l.gamma_kl, 0.25);
  ASSERT_TRUE(l.has_flow());
  torch::NoGradGuard no_grad;
  const torch::Tensor x = torch::randn({2, 51, 51});
  auto [mu, logstd] = m.net->encode(x.narrow(1, 0, 50));
  auto [mu2, logstd2] = l.net->encode(x.narrow(1, 0, 50));
  EXPECT_TRUE(torch::equal(mu, mu2));
  EXPECT_TRUE(torch::equal(m.net->decode(mu, x.select(1, 0), 50), l.net->decode(mu2, x.select(1, 0), 50)));
  EXPECT_TRUE(torch::equal(m.flow->forward(mu).first, l.flow->forward(mu).first));
  EXPECT_TRUE(torch::equal(m.normalize(x), l.normalize(x)));
}

// Found by fuzzing (tests/fuzz/regressions/model_file): a file whose options ask for a far bigger
// network than its weights (latent 6 000: ~1.5 GB of LSTMs) was built in full before the weights were
// compared. Now the build stops at what the file can hold, at once, with a model error.
TEST(BehaviorModelFile, OptionsBiggerThanTheWeightsFailBeforeTheyAreAllocated) {
  test::TempDir tmp;
  BehaviorModel m = small_model();
  m.options.network.latent_dim = 6000;
  save_behavior_model(m, tmp.file("big.pt"));
  const auto t0 = std::chrono::steady_clock::now();
  try {
    load_behavior_model(tmp.file("big.pt"));
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kModel);
    EXPECT_NE(std::string(e.what()).find("more memory"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("big.pt"), std::string::npos) << e.what();
  }
  std::printf("refused in %.2f s\n", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  // The shipped model still loads under the same cap.
  EXPECT_NO_THROW(load_behavior_model(std::string(REENACT_SOURCE_DIR) + "/models/behavior/cmu.pt"));
}

TEST(BehaviorModelFile, ErrorsNameTheFile) {
  test::TempDir tmp;
  try {
    load_behavior_model(tmp.file("missing.pt"));
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kModel);
    EXPECT_NE(std::string(e.what()).find("missing.pt"), std::string::npos);
  }
  std::ofstream(tmp.file("junk.pt")) << "not a model";
  try {
    load_behavior_model(tmp.file("junk.pt"));
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kModel);
    EXPECT_NE(std::string(e.what()).find("junk.pt"), std::string::npos);
  }
  // A torch archive that is not a behavior model.
  torch::serialize::OutputArchive other;
  other.write("weights", torch::zeros({3}));
  other.save_to(tmp.file("other.pt"));
  try {
    load_behavior_model(tmp.file("other.pt"));
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kModel);
    EXPECT_NE(std::string(e.what()).find("not a reenact behavior model"), std::string::npos);
  }
  // The right kind, but entries of the wrong type (a string version, a number for the options, a
  // canonical block that is not YAML): a model error naming the file, not libtorch's type assert.
  auto entries = [](torch::serialize::OutputArchive& a, c10::IValue version, c10::IValue options) {
    a.write("format", c10::IValue(std::string("reenact-behavior-model")));
    a.write("version", version);
    a.write("options", options);
  };
  torch::serialize::OutputArchive bad_version, bad_options, bad_canonical;
  entries(bad_version, c10::IValue(std::string("one")), c10::IValue(std::string("{}")));
  entries(bad_options, c10::IValue(int64_t{1}), c10::IValue(3.5));
  entries(bad_canonical, c10::IValue(int64_t{1}), c10::IValue(to_yaml(BehaviorOptions{})));
  bad_canonical.write("canonical", c10::IValue(std::string("{unclosed: [")));
  bad_version.save_to(tmp.file("bad_version.pt"));
  bad_options.save_to(tmp.file("bad_options.pt"));
  bad_canonical.save_to(tmp.file("bad_canonical.pt"));
  for (const char* name : {"bad_version.pt", "bad_options.pt", "bad_canonical.pt"}) {
    try {
      load_behavior_model(tmp.file(name));
      FAIL() << name;
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::kModel) << name;
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("damaged behavior model"), std::string::npos) << e.what();
    }
  }
}

TEST(BehaviorOptions, ConfigsLoadAndBadValuesAreConfigErrors) {
  const std::string root = REENACT_SOURCE_DIR;
  for (const char* c : {"paper", "cpu", "eval/full", "eval/no_posture", "eval/cvae", "eval/cae", "eval/full_gamma_c_0.1"}) {
    const BehaviorOptions o = read_behavior_options(root + "/configs/behavior/" + c + ".yaml");
    EXPECT_EQ(to_yaml(parse_behavior_options(to_yaml(o), "round trip")), to_yaml(o)) << c;
  }
  EXPECT_EQ(read_behavior_options(root + "/configs/behavior/paper.yaml").network.latent_dim, 1024);
  auto expect_config_error = [](const std::string& yaml, const std::string& needle) {
    try {
      parse_behavior_options(yaml, "test.yaml");
      FAIL() << yaml;
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::kConfig);
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_config_error("network: {latent_dim: 15}", "network.latent_dim = 15");
  expect_config_error("objective: {objective: vae}", "objective = 'vae'");
  expect_config_error("training: {epochs: 0}", "training.epochs = 0");
  expect_config_error("training: {epoch: 3}", "epoch");
  expect_config_error("flow: {blocks: two}", "blocks");
}

}  // namespace
}  // namespace reenact::behavior
