#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "seg/dataset.h"
#include "seg/infer.h"
#include "seg/metrics.h"
#include "seg/model.h"
#include "seg/model_io.h"
#include "seg/train.h"

using namespace crackscan::seg;
namespace fs = std::filesystem;

namespace {

SegModelConfig tinyConfig(const std::string& backbone = "resnet18") {
  SegModelConfig c;
  c.backbone = backbone;
  c.width = 8;
  c.aspp_channels = 16;
  c.low_level_channels = 8;
  c.decoder_channels = 16;
  return c;
}

fs::path tempDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("crackscan_seg_test_" + name + "_" +
                                                  std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// A synthetic crack image: grey noise with a dark diagonal line, and its mask.
Sample syntheticSample(int w, int h, std::uint64_t seed) {
  cv::RNG rng(seed);
  Sample s;
  s.image = cv::Mat(h, w, CV_8UC3);
  rng.fill(s.image, cv::RNG::NORMAL, cv::Scalar::all(150), cv::Scalar::all(15));
  s.mask = cv::Mat::zeros(h, w, CV_8U);
  cv::line(s.mask, {w / 8, h / 6}, {w - w / 6, h - h / 8}, 1, 3);
  s.image.setTo(cv::Scalar::all(60), s.mask);
  s.name = "synthetic";
  return s;
}

void writePair(const fs::path& root, const std::string& stem, cv::Size img, cv::Size mask,
               bool with_mask = true) {
  fs::create_directories(root / "images");
  fs::create_directories(root / "masks");
  cv::imwrite((root / "images" / (stem + ".jpg")).string(), cv::Mat(img, CV_8UC3, cv::Scalar::all(120)));
  if (with_mask)
    cv::imwrite((root / "masks" / (stem + ".png")).string(), cv::Mat(mask, CV_8U, cv::Scalar(0)));
}

}  // namespace

TEST(SegModel, OutputShapesEachBackbone) {
  torch::NoGradGuard ng;
  for (const std::string b : {"resnet18", "resnet34", "resnet50", "resnet101"}) {
    for (int os : {16, 8}) {
      auto cfg = tinyConfig(b);
      cfg.output_stride = os;
      DeepLabV3Plus net(cfg);
      net->eval();
      const auto y = net->forward(torch::randn({2, 3, 64, 80}));
      EXPECT_EQ(y.sizes(), (std::vector<int64_t>{2, 1, 64, 80})) << b << " OS " << os;
    }
  }
}

TEST(SegModel, PaperResNet101Forward) {
  torch::NoGradGuard ng;
  DeepLabV3Plus net(SegModelConfig::paperResNet101());
  net->eval();
  EXPECT_GT(parameterCount(*net), 40'000'000);  // ResNet-101 + ASPP + decoder
  const auto y = net->forward(torch::randn({1, 3, 64, 64}));
  EXPECT_EQ(y.sizes(), (std::vector<int64_t>{1, 1, 64, 64}));
  EXPECT_TRUE(torch::isfinite(y).all().item<bool>());
}

TEST(SegModel, ConfigCheckNamesField) {
  auto c = tinyConfig();
  c.output_stride = 32;
  try {
    c.check();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("output_stride"), std::string::npos);
  }
  c = tinyConfig("vgg");
  EXPECT_THROW(DeepLabV3Plus{c}, std::invalid_argument);
}

TEST(SegInfer, TileOriginsCoverAxis) {
  EXPECT_EQ(tileOrigins(100, 128, 16), std::vector<int>{0});
  for (int n : {300, 1000, 4096}) {
    const auto v = tileOrigins(n, 256, 64);
    EXPECT_EQ(v.front(), 0);
    EXPECT_EQ(v.back(), n - 256);
    for (size_t i = 1; i < v.size(); ++i) EXPECT_LE(v[i] - v[i - 1], 256 - 64);
  }
}

TEST(SegInfer, TiledEqualsWholeImage) {
  // Without the image-pooling branch the network is translation-equivariant up to padding
  // effects at tile borders, which the raised-cosine blend keeps small.
  torch::manual_seed(3);
  auto cfg = tinyConfig();
  cfg.aspp_pooling = false;
  DeepLabV3Plus net(cfg);
  net->eval();
  const Normalization norm;
  const Sample s = syntheticSample(300, 236, 5);
  PredictOptions whole;
  whole.tile = 512;
  PredictOptions tiled;
  tiled.tile = 160;
  tiled.overlap = 64;
  tiled.tile_batch = 2;
  const cv::Mat a = predictProbability(net, norm, s.image, whole);
  const cv::Mat b = predictProbability(net, norm, s.image, tiled);
  ASSERT_EQ(a.size(), s.image.size());
  ASSERT_EQ(b.size(), s.image.size());
  cv::Mat d;
  cv::absdiff(a, b, d);
  EXPECT_LT(cv::mean(d)[0], 0.01);
  double mx = 0;
  cv::minMaxLoc(d, nullptr, &mx);
  EXPECT_LT(mx, 0.1);
  // One tile covering the image is exactly the whole-image path.
  PredictOptions one = tiled;
  one.tile = 300;
  one.overlap = 16;
  cv::absdiff(a, predictProbability(net, norm, s.image, one), d);
  cv::minMaxLoc(d, nullptr, &mx);
  EXPECT_LT(mx, 1e-5);
}

TEST(SegInfer, CascadeRunsFineTilesOnlyWhereTheCoarsePassMayHoldACrack) {
  torch::manual_seed(4);
  DeepLabV3Plus net(tinyConfig());
  net->eval();
  const Normalization norm;
  const Sample s = syntheticSample(300, 236, 6);
  PredictOptions c;
  c.tile = 512;
  c.cascade_factor = 2;
  c.cascade_tile = 128;
  c.cascade_overlap = 32;
  c.cascade_min_px = 200;
  // Every tile marked: exactly the tiled prediction with the cascade's tile grid.
  c.cascade_threshold = 0.0;
  CascadeStats st;
  const cv::Mat all = predictProbability(net, norm, s.image, c, &st);
  PredictOptions tiled;
  tiled.tile = 128;
  tiled.overlap = 32;
  cv::Mat d;
  cv::absdiff(all, predictProbability(net, norm, s.image, tiled), d);
  double mx = 0;
  cv::minMaxLoc(d, nullptr, &mx);
  EXPECT_LT(mx, 1e-5);
  EXPECT_EQ(st.tiles, 9);  // 3 x 3 tiles of 128 over 300 x 236
  EXPECT_EQ(st.fine_tiles, st.tiles);
  // No tile marked: the coarse pass (half resolution), brought back to the input's size.
  c.cascade_threshold = 0.999;
  const cv::Mat none = predictProbability(net, norm, s.image, c, &st);
  EXPECT_EQ(st.fine_tiles, 0);
  EXPECT_EQ(none.size(), s.image.size());
  PredictOptions half;
  half.tile = 512;
  half.downscale = 300.0 / 150.0;
  cv::absdiff(none, predictProbability(net, norm, s.image, half), d);
  cv::minMaxLoc(d, nullptr, &mx);
  EXPECT_LT(mx, 1e-5);
  // Smaller frames run in one pass; bad values are named.
  c.cascade_min_px = 400;
  predictProbability(net, norm, s.image, c, &st);
  EXPECT_EQ(st.tiles, 0);
  c.cascade_factor = 1;
  EXPECT_THROW(c.check(), std::invalid_argument);
  c.cascade_factor = 2;
  c.cascade_tile = 100;
  EXPECT_THROW(c.check(), std::invalid_argument);
}

TEST(SegInfer, DownscaleKeepsSize) {
  DeepLabV3Plus net(tinyConfig());
  net->eval();
  PredictOptions o;
  o.downscale = 2.5;
  const cv::Mat p = predictProbability(net, Normalization{}, syntheticSample(211, 97, 1).image, o);
  EXPECT_EQ(p.size(), cv::Size(211, 97));
  EXPECT_EQ(p.type(), CV_32F);
  // Below 1 the network runs on an enlarged copy (thin cracks); the map still has the input's size.
  o.downscale = 0.5;
  const cv::Mat q = predictProbability(net, Normalization{}, syntheticSample(211, 97, 1).image, o);
  EXPECT_EQ(q.size(), cv::Size(211, 97));
  o.downscale = 0;
  EXPECT_THROW(o.check(), std::invalid_argument);
}

TEST(SegInfer, TestTimeAugmentationAveragesInvertedViews) {
  torch::manual_seed(11);
  DeepLabV3Plus net(tinyConfig());
  net->eval();
  const Normalization norm;
  // Sides that are multiples of 16 (no padding) and unequal (a wrong inverse transpose shows).
  const cv::Mat img = syntheticSample(160, 96, 4).image;
  PredictOptions one, two, all;
  two.tta = 2;
  all.tta = 8;
  const cv::Mat p = predictProbability(net, norm, img, one);
  cv::Mat mirrored, back, d;
  cv::flip(img, mirrored, 1);
  cv::flip(predictProbability(net, norm, mirrored, one), back, 1);
  cv::absdiff(predictProbability(net, norm, img, two), (p + back) / 2, d);
  double mx = 0;
  cv::minMaxLoc(d, nullptr, &mx);
  EXPECT_LT(mx, 1e-5);
  // Averaged over the whole dihedral group the map is equivariant: predicting the transposed
  // image gives the transposed map, which a single view does not.
  cv::Mat transposed, t_map;
  cv::transpose(img, transposed);
  const cv::Mat q = predictProbability(net, norm, img, all);
  ASSERT_EQ(q.size(), img.size());
  cv::transpose(predictProbability(net, norm, transposed, all), t_map);
  cv::absdiff(q, t_map, d);
  cv::minMaxLoc(d, nullptr, &mx);
  EXPECT_LT(mx, 1e-5);
  cv::Mat t_single;
  cv::transpose(predictProbability(net, norm, transposed, one), t_single);
  cv::absdiff(p, t_single, d);
  cv::minMaxLoc(d, nullptr, &mx);
  EXPECT_GT(mx, 1e-4);
  // The same on a square input (OpenCV would transpose it in place if a view shared its buffer),
  // which must also be left as it was.
  const cv::Mat square = syntheticSample(96, 96, 6).image, before = square.clone();
  cv::Mat sq_t;
  cv::transpose(square, sq_t);
  const cv::Mat qs = predictProbability(net, norm, square, all);
  cv::transpose(predictProbability(net, norm, sq_t, all), t_map);
  cv::absdiff(qs, t_map, d);
  cv::minMaxLoc(d, nullptr, &mx);
  EXPECT_LT(mx, 1e-5);
  cv::absdiff(square, before, d);
  EXPECT_EQ(cv::countNonZero(d.reshape(1)), 0);
  PredictOptions bad;
  bad.tta = 3;
  EXPECT_THROW(bad.check(), std::invalid_argument);
}

TEST(SegMetrics, HandMadeMasks) {
  cv::Mat t = cv::Mat::zeros(4, 4, CV_8U), p = cv::Mat::zeros(4, 4, CV_8U);
  t(cv::Rect(0, 0, 2, 2)).setTo(255);  // 4 crack pixels
  p(cv::Rect(1, 0, 2, 2)).setTo(1);    // 4 predicted, 2 overlap
  SegMetrics m;
  m.addImage(p, t);
  EXPECT_EQ(m.total.tp, 2);
  EXPECT_EQ(m.total.fp, 2);
  EXPECT_EQ(m.total.fn, 2);
  EXPECT_EQ(m.total.tn, 10);
  EXPECT_DOUBLE_EQ(m.iou(), 2.0 / 6.0);
  EXPECT_DOUBLE_EQ(m.total.precision(), 0.5);
  EXPECT_DOUBLE_EQ(m.total.recall(), 0.5);
  EXPECT_DOUBLE_EQ(m.total.f1(), 0.5);
  // Second image: perfect, 1 crack pixel. Set IoU accumulates counts, not image means.
  cv::Mat t2 = cv::Mat::zeros(4, 4, CV_8U);
  t2.at<uchar>(3, 3) = 255;
  m.addImage(t2.clone(), t2);
  EXPECT_DOUBLE_EQ(m.iou(), 3.0 / 7.0);
  EXPECT_DOUBLE_EQ(m.meanImageIou(), (2.0 / 6.0 + 1.0) / 2.0);
  // Empty truth and prediction: IoU 1 for that image.
  cv::Mat z = cv::Mat::zeros(4, 4, CV_8U);
  BinaryConfusion c;
  c.add(z, z);
  EXPECT_DOUBLE_EQ(c.iou(), 1.0);
  EXPECT_THROW(c.add(cv::Mat::zeros(3, 4, CV_8U), z), std::invalid_argument);
}

TEST(SegData, PairingAndSubset) {
  const fs::path d = tempDir("pairing");
  writePair(d, "b", {40, 30}, {40, 30});
  writePair(d, "a", {40, 30}, {40, 30});
  writePair(d, "c", {40, 30}, {40, 30});
  const auto s = listSamples(d.string());
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(fs::path(s[0].image).stem(), "a");
  EXPECT_EQ(fs::path(s[0].mask).filename(), "a.png");
  const auto loaded = loadSample(s[1]);
  EXPECT_EQ(loaded.image.size(), cv::Size(40, 30));
  EXPECT_EQ(loaded.mask.type(), CV_8U);
  const auto k1 = selectSubset(s, 2, 10), k2 = selectSubset(s, 2, 10);
  ASSERT_EQ(k1.size(), 2u);
  EXPECT_EQ(k1[0].image, k2[0].image);
  EXPECT_EQ(k1[1].image, k2[1].image);
  EXPECT_EQ(selectSubset(s, 10, 1).size(), 3u);
  // The hold-out depends only on its seed and partitions the set.
  const auto h1 = holdOut(s, 0.34, 5), h2 = holdOut(s, 0.34, 5);
  ASSERT_EQ(h1.val.size(), 1u);
  ASSERT_EQ(h1.train.size(), 2u);
  EXPECT_EQ(h1.val[0].image, h2.val[0].image);
  for (const auto& t : h1.train) EXPECT_NE(t.image, h1.val[0].image);
  EXPECT_TRUE(holdOut(s, 0, 5).val.empty());
  EXPECT_THROW(holdOut(s, 1.0, 5), std::invalid_argument);
  fs::remove_all(d);
}

TEST(SegData, MissingMaskAndSizeMismatch) {
  const fs::path d = tempDir("bad");
  writePair(d, "ok", {40, 30}, {40, 30});
  writePair(d, "nomask", {40, 30}, {40, 30}, false);
  try {
    listSamples(d.string());
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("nomask"), std::string::npos) << e.what();
  }
  const fs::path d2 = tempDir("size");
  writePair(d2, "big", {40, 30}, {20, 30});
  const auto s = listSamples(d2.string());
  try {
    loadSample(s[0]);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("big.png"), std::string::npos) << e.what();
  }
  EXPECT_THROW(listSamples((d / "nothing").string()), std::runtime_error);
  fs::remove_all(d);
  fs::remove_all(d2);
}

TEST(SegData, AugmentShapesAndDeterminism) {
  const Sample s = syntheticSample(120, 90, 2);
  AugmentOptions o;
  o.crop = 64;
  std::mt19937_64 r1(7), r2(7);
  const Sample a = augment(s, o, r1), b = augment(s, o, r2);
  EXPECT_EQ(a.image.size(), cv::Size(64, 64));
  EXPECT_EQ(a.mask.size(), cv::Size(64, 64));
  double mx = 0;
  cv::minMaxLoc(a.mask, nullptr, &mx);
  EXPECT_LE(mx, 1.0);
  EXPECT_EQ(cv::norm(a.image, b.image, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(a.mask, b.mask, cv::NORM_INF), 0.0);
}

TEST(SegData, AreaZoomOutKeepsAThinCrackLabelled) {
  // A 2 px dark crack on grey; at zoom 0.3 it covers ~60 % of an output pixel's width.
  Sample s;
  s.image = cv::Mat(600, 600, CV_8UC3, cv::Scalar(150, 150, 150));
  s.mask = cv::Mat::zeros(600, 600, CV_8U);
  cv::line(s.image, {300, 0}, {300, 599}, cv::Scalar(60, 60, 60), 2);
  cv::line(s.mask, {300, 0}, {300, 599}, cv::Scalar(1), 2);
  AugmentOptions o;
  o.crop = 128;
  o.scale_min = o.scale_max = 0.3;
  o.free_rotation_prob = 0;
  o.blur_prob = 0;
  o.crack_centre_prob = 1;
  o.area_zoom_out = true;
  std::mt19937_64 rng(3);
  const Sample a = augment(s, o, rng);
  // The crack spans the crop (vertical or, after a 90 deg turn, horizontal): >= 90 % of its
  // length labelled, and the label stays 1-2 px wide.
  cv::Mat rows, cols;
  cv::reduce(a.mask, rows, 1, cv::REDUCE_MAX);
  cv::reduce(a.mask, cols, 0, cv::REDUCE_MAX);
  const int along = std::max(cv::countNonZero(rows), cv::countNonZero(cols));
  EXPECT_GE(along, 0.9 * o.crop);
  EXPECT_LE(cv::countNonZero(a.mask), 2.5 * o.crop);
  // Area averaging makes it faint (150 - ~0.6 x 90), where point sampling keeps its full depth.
  double lo = 0, lo_sampled = 0;
  cv::minMaxLoc(a.image.reshape(1), &lo);
  o.area_zoom_out = false;
  std::mt19937_64 rng2(3);
  cv::minMaxLoc(augment(s, o, rng2).image.reshape(1), &lo_sampled);
  std::printf("darkest grey: area %.0f, sampled %.0f\n", lo, lo_sampled);
  EXPECT_GT(lo, 80);
  EXPECT_GT(lo, lo_sampled + 10);
}

TEST(SegData, LineDistractorsAndFadeKeepLabels) {
  Sample s;
  s.image = cv::Mat(200, 200, CV_8UC3, cv::Scalar(160, 160, 160));
  s.mask = cv::Mat::zeros(200, 200, CV_8U);
  AugmentOptions o;
  o.crop = 128;
  o.blur_prob = 0;
  o.brightness = o.contrast = 0;
  o.line_distractor_prob = 1;
  std::mt19937_64 rng(5);
  const Sample a = augment(s, o, rng);
  double lo = 0;
  cv::minMaxLoc(a.image.reshape(1), &lo);
  EXPECT_LT(lo, 150);                       // a line was drawn (>= 10 % darker)
  EXPECT_EQ(cv::countNonZero(a.mask), 0);   // and is not a crack
  // Fading: a dark crack moves towards the grey background, its label stays.
  cv::line(s.image, {100, 0}, {100, 199}, cv::Scalar(40, 40, 40), 3);
  cv::line(s.mask, {100, 0}, {100, 199}, cv::Scalar(1), 3);
  o.line_distractor_prob = 0;
  o.fade_prob = 1;
  o.fade_max = 1;
  o.crack_centre_prob = 1;
  o.scale_min = o.scale_max = 1;
  o.free_rotation_prob = 0;
  double faded = 0, plain = 0;
  for (int seed = 0; seed < 8; ++seed) {
    std::mt19937_64 r1(seed);
    const Sample f = augment(s, o, r1);
    ASSERT_GT(cv::countNonZero(f.mask), 0);
    faded += cv::mean(f.image, f.mask)[0];
  }
  o.fade_prob = 0;
  for (int seed = 0; seed < 8; ++seed) {
    std::mt19937_64 r1(seed);
    const Sample f = augment(s, o, r1);
    plain += cv::mean(f.image, f.mask)[0];
  }
  EXPECT_GT(faded, plain + 8 * 20);  // on average k ~ 0.5 of the 120 grey levels of contrast
  o.fade_max = 1.5;
  EXPECT_THROW(o.check(), std::invalid_argument);
}

TEST(SegTrain, CheckpointRoundTrip) {
  const fs::path d = tempDir("ckpt");
  torch::manual_seed(1);
  DeepLabV3Plus a(tinyConfig());
  torch::optim::AdamW opt_a(a->parameters(), torch::optim::AdamWOptions(1e-3));
  // One step so the optimizer has state.
  const auto x = torch::randn({2, 3, 32, 32});
  const auto y = (torch::rand({2, 1, 32, 32}) > 0.9).to(torch::kFloat32);
  bceDiceLoss(a->forward(x), y).backward();
  opt_a.step();
  CheckpointState st;
  st.epoch = 7;
  st.best_val_iou = 0.42;
  st.best_epoch = 5;
  const std::string path = (d / "c.pt").string();
  saveCheckpoint(path, a, opt_a, st, "{}");
  const auto rng_next = torch::rand({4});  // RNG continues after the save...

  torch::manual_seed(99);
  DeepLabV3Plus b(tinyConfig());
  torch::optim::AdamW opt_b(b->parameters(), torch::optim::AdamWOptions(1e-3));
  const auto st_b = loadCheckpoint(path, b, opt_b);
  EXPECT_EQ(st_b.epoch, 7);
  EXPECT_EQ(st_b.best_epoch, 5);
  EXPECT_DOUBLE_EQ(st_b.best_val_iou, 0.42);
  EXPECT_TRUE(torch::equal(torch::rand({4}), rng_next));  // ...and resumes identically
  auto pa = a->named_parameters(), pb = b->named_parameters();
  for (const auto& p : pa) EXPECT_TRUE(torch::equal(p.value(), pb[p.key()])) << p.key();
  auto ba = a->named_buffers(), bb = b->named_buffers();
  for (const auto& p : ba) EXPECT_TRUE(torch::equal(p.value(), bb[p.key()])) << p.key();
  EXPECT_EQ(opt_b.state().size(), opt_a.state().size());
  fs::remove_all(d);
}

TEST(SegModelIo, SaveLoadAndMismatchNamesKey) {
  const fs::path d = tempDir("io");
  DeepLabV3Plus a(tinyConfig());
  Normalization n;
  n.mean[1] = 0.4f;
  const std::string path = (d / "m.pt").string();
  saveModel(a, n, 0.4f, path, {{"note", "test"}});
  auto m = loadModel(path);
  EXPECT_FLOAT_EQ(m.threshold, 0.4f);
  EXPECT_FLOAT_EQ(m.norm.mean[1], 0.4f);
  EXPECT_EQ(m.meta.at("note"), "test");
  EXPECT_TRUE(torch::equal(m.net->named_parameters()["classifier.bias"],
                           a->named_parameters()["classifier.bias"]));
  // Edit the JSON so the architecture no longer matches the weights.
  nlohmann::json j;
  std::ifstream(metaPathFor(path)) >> j;
  j["model"]["decoder_channels"] = 24;
  std::ofstream(metaPathFor(path)) << j.dump();
  try {
    loadModel(path);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("decoder."), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("shape"), std::string::npos) << e.what();
  }
  EXPECT_THROW(loadModel((d / "none.pt").string()), std::runtime_error);
  fs::remove_all(d);
}

TEST(SegModelIo, InputClaheRoundTripAndBadValueNamesField) {
  const fs::path d = tempDir("io_clahe");
  DeepLabV3Plus a(tinyConfig());
  Normalization n;
  n.clahe_clip = 1.5f;
  n.clahe_tile_px = 48;
  const std::string path = (d / "m.pt").string();
  saveModel(a, n, 0.5f, path);
  auto m = loadModel(path);
  EXPECT_FLOAT_EQ(m.norm.clahe_clip, 1.5f);
  EXPECT_EQ(m.norm.clahe_tile_px, 48);
  // A model without the key (every model before commit 016288d) has CLAHE off.
  saveModel(a, Normalization{}, 0.5f, path);
  EXPECT_EQ(loadModel(path).norm.clahe_clip, 0.0f);
  nlohmann::json j;
  std::ifstream(metaPathFor(path)) >> j;
  j["input"]["clahe"] = {{"clip", -2.0}, {"tile_px", 64}};
  std::ofstream(metaPathFor(path)) << j.dump();
  try {
    loadModel(path);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("'input'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("clahe_clip"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("m.json"), std::string::npos) << e.what();
  }
  j["input"]["clahe"] = {{"clip", "high"}, {"tile_px", 64}};
  std::ofstream(metaPathFor(path)) << j.dump();
  EXPECT_THROW(loadModel(path), std::runtime_error);
  fs::remove_all(d);
}

TEST(SegModelIo, FuzzDescriptionsAreRefusedNamingTheFileAndField) {
  // Inputs found while fuzzing the model description (docs/fuzzing.md: model_json_fuzz).
  const fs::path d = tempDir("io_fuzz");
  const std::string path = (d / "m.json").string();
  auto expectRefused = [&](const std::string& text, const std::string& field) {
    std::ofstream(path) << text;
    try {
      readModelDescription(path);
      ADD_FAILURE() << "accepted: " << text;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("m.json"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  expectRefused("[1, 2]", "not a JSON object");  // not an object: contains() was false, defaults used
  expectRefused(R"({"model": 3})", "'model'");
  expectRefused(R"({"model": {"width": 1e20}})", "width");  // float to int: UB in nlohmann's cast
  expectRefused(R"({"model": {"aspp_rates": [6, 12.5]}})", "aspp_rates");
  expectRefused(R"({"model": {"decoder_channels": 4294967296}})", "decoder_channels");
  expectRefused(R"({"model": {"width": 100000}})", "width");  // a network of terabytes
  expectRefused(R"({"model": {"backbone": "vgg"}})", "backbone");  // bare std::invalid_argument before
  expectRefused(R"({"model": {}, "threshold": "high"})", "threshold");  // nlohmann type_error before
  expectRefused(R"({"model": {}, "threshold": 2})", "threshold");
  expectRefused(R"({"model": {}, "input": [0.5]})", "'input'");
  expectRefused(R"({"model": {}, "input": {"mean": [1e39, 0, 0]}})", "mean");
  expectRefused(R"({"model": {}, "input": {"clahe": {"clip": 1, "tile_px": 1e10}}})", "tile_px");
  std::ofstream(path) << R"({"model": {"backbone": "mobilenet_v3_large"}, "threshold": 0.25})";
  const ModelDescription m = readModelDescription(path);
  EXPECT_EQ(m.config.backbone, "mobilenet_v3_large");
  EXPECT_FLOAT_EQ(m.threshold, 0.25f);
  fs::remove_all(d);
}

TEST(SegModelIo, ShippedDefaultModelLoadsAndPredicts) {
  // The model that predict and the pipeline load by default (models/crackseg-default.{pt,json}).
  const std::string path = std::string(CRACKSCAN_TEST_SOURCE_DIR) + "/models/crackseg-default.pt";
  auto m = loadModel(path);
  EXPECT_EQ(m.net->config().backbone, "resnet18");
  EXPECT_GT(m.threshold, 0.0f);
  EXPECT_LT(m.threshold, 1.0f);
  EXPECT_GT(m.norm.clahe_clip, 0.0f);  // the shipped model equalises its input
  EXPECT_FALSE(m.meta.at("training").at("command").get<std::string>().empty());
  const cv::Mat p = predictProbability(m.net, m.norm, syntheticSample(97, 75, 3).image);
  ASSERT_EQ(p.size(), cv::Size(97, 75));
  double lo = 0, hi = 0;
  cv::minMaxLoc(p, &lo, &hi);
  EXPECT_GE(lo, 0.0);
  EXPECT_LE(hi, 1.0);
}

TEST(SegData, EqualizeContrastRaisesAFaintLine) {
  // A faint line (about 5 grey levels) on a flat bright background: CLAHE must widen the gap, and it
  // leaves the image untouched when off.
  cv::Mat img(128, 192, CV_8UC3, cv::Scalar::all(200));
  cv::RNG rng(2);
  cv::Mat noise(img.size(), CV_8UC3);
  rng.fill(noise, cv::RNG::UNIFORM, cv::Scalar::all(0), cv::Scalar::all(3));
  img += noise;
  cv::line(img, {10, 64}, {180, 70}, cv::Scalar::all(196), 2);
  cv::Mat line_mask = cv::Mat::zeros(img.size(), CV_8U);
  cv::line(line_mask, {10, 64}, {180, 70}, 255, 2);
  Normalization off;
  EXPECT_EQ(equalizeContrast(img, off).data, img.data);
  Normalization on;
  on.clahe_clip = 2.0f;
  on.clahe_tile_px = 64;
  const cv::Mat eq = equalizeContrast(img, on);
  ASSERT_EQ(eq.size(), img.size());
  ASSERT_EQ(eq.type(), CV_8UC3);
  auto gap = [&](const cv::Mat& m) {
    cv::Mat g;
    cv::cvtColor(m, g, cv::COLOR_BGR2GRAY);
    return cv::mean(g, ~line_mask)[0] - cv::mean(g, line_mask)[0];
  };
  EXPECT_GT(gap(eq), 1.4 * gap(img));  // about 1.6x at clip 2
  on.clahe_tile_px = 4;
  EXPECT_THROW(on.check(), std::invalid_argument);
}

TEST(SegTrain, LossOverfitsOneImage) {
  torch::manual_seed(0);
  auto cfg = tinyConfig();
  cfg.dropout = 0;
  DeepLabV3Plus net(cfg);
  net->train();
  const Sample s = syntheticSample(64, 64, 4);
  const Normalization norm;
  const auto x = torch::cat({imageToTensor(s.image, norm), imageToTensor(s.image, norm)});
  const auto y = torch::from_blob(const_cast<uchar*>(s.mask.data), {1, 1, 64, 64}, torch::kUInt8)
                     .to(torch::kFloat32)
                     .repeat({2, 1, 1, 1});
  torch::optim::AdamW opt(net->parameters(), torch::optim::AdamWOptions(1e-2));
  double first = 0, last = 0;
  for (int i = 0; i < 40; ++i) {
    opt.zero_grad();
    auto l = bceDiceLoss(net->forward(x), y);
    l.backward();
    opt.step();
    if (i == 0) first = l.item<double>();
    last = l.item<double>();
  }
  EXPECT_LT(last, 0.5 * first);
  // Train-mode fit: the crack is found.
  torch::NoGradGuard ng;
  const auto p = (torch::sigmoid(net->forward(x)) > 0.5).to(torch::kFloat32);
  const double inter = (p * y).sum().item<double>(), uni = ((p + y) > 0).sum().item<double>();
  EXPECT_GT(inter / uni, 0.5);
}

TEST(SegTrain, LossSanity) {
  const auto t = torch::zeros({1, 1, 8, 8});
  auto good = torch::full({1, 1, 8, 8}, -10.0), bad = torch::full({1, 1, 8, 8}, 10.0);
  EXPECT_LT(bceDiceLoss(good, t).item<double>(), bceDiceLoss(bad, t).item<double>());
  EXPECT_TRUE(std::isfinite(bceDiceLoss(good, t).item<double>()));
}
