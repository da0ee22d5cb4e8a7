#pragma once
// Crack segmentation data: images/ + masks/ folders (mask = same stem, PNG, 0/255), in-memory
// cache, augmentation (OpenCV) and a background batch producer.
#include <opencv2/core.hpp>

#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace crackscan::seg {

/// One image/mask pair on disk.
struct SamplePath {
  std::string image;
  std::string mask;
};

/// Pairs every image in `root`/images with `root`/masks/<stem>.png. Throws std::runtime_error
/// naming the root or the image when a folder or a mask is missing. Sorted by image path.
std::vector<SamplePath> listSamples(const std::string& root);
/// Lists several roots, concatenated in the given order.
std::vector<SamplePath> listSamples(const std::vector<std::string>& roots);

/// A decoded pair: BGR 8-bit image and a binary mask (0/1, CV_8U) of the same size.
struct Sample {
  cv::Mat image;
  cv::Mat mask;
  std::string name;  ///< image path
};

/// Reads one pair; throws naming the file when unreadable or when the sizes differ.
Sample loadSample(const SamplePath& p);
std::vector<Sample> loadSamples(const std::vector<SamplePath>& paths);

/// Deterministic subset of `n` samples (fixed seed), e.g. the K-shot subset; n >= size -> all.
std::vector<SamplePath> selectSubset(const std::vector<SamplePath>& all, std::size_t n,
                                     std::uint64_t seed);

/// `all` split into training and a held-out validation subset of round(fraction x size) samples
/// (selectSubset with `seed`); both keep `all`'s order.
struct HoldOutSplit {
  std::vector<SamplePath> train, val;
};
HoldOutSplit holdOut(const std::vector<SamplePath>& all, double fraction, std::uint64_t seed);

struct AugmentOptions {
  int crop = 256;                  ///< output side [px]
  double scale_min = 0.7;          ///< random zoom range (log-uniform)
  double scale_max = 1.4;
  bool flips = true;               ///< horizontal + vertical flips
  bool rot90 = true;               ///< multiples of 90 deg
  double free_rotation_deg = 30;   ///< +- free rotation bound [deg]
  double free_rotation_prob = 0.3;
  double blur_prob = 0.3;          ///< Gaussian blur, sigma in [0.4, 1.5] px
  double brightness = 25;          ///< +- additive [grey levels]
  double contrast = 0.25;          ///< +- multiplicative
  double crack_centre_prob = 0.5;  ///< prob. of centring the crop on a crack pixel
  /// Zoom-out (scale < 1) by area averaging before the warp, and a crack label wherever the
  /// crack covers >= mask_coverage of an output pixel: thin cracks stay thin, faint and labelled
  /// instead of aliasing into dots and losing their label (off = the behaviour of models before commit 079e861).
  bool area_zoom_out = false;
  double mask_coverage = 0.25;
  /// Hard negatives: with this probability per crop, 1-3 straight dark lines (formwork joints,
  /// saw cuts, cable shadows) are drawn across the crop; their pixels keep their label.
  double line_distractor_prob = 0;
  /// With this probability per crop, the cracks are faded towards the local background by a
  /// factor in [0, fade_max] (faint, low-contrast cracks keep their label).
  double fade_prob = 0;
  double fade_max = 0.6;
  void check() const;
};

/// One augmented crop (image BGR 8U crop x crop, mask 0/1 8U).
Sample augment(const Sample& s, const AugmentOptions& opt, std::mt19937_64& rng);

/// Image normalisation stored with a model: x' = (x / 255 - mean) / std, per RGB channel.
/// Network input: optional local contrast equalisation, then per-channel (x/255 - mean) / std.
struct Normalization {
  float mean[3] = {0.5f, 0.5f, 0.5f};
  float std[3] = {0.25f, 0.25f, 0.25f};
  /// CLAHE clip limit on the Lab lightness before normalising (0 = off). Faint, thin cracks on
  /// bright low-contrast concrete reach the contrast of the training cracks (docs/segmentation.md).
  float clahe_clip = 0.0f;
  int clahe_tile_px = 64;  ///< [px, at the network's resolution] CLAHE tile side
  void check() const;
};

/// `bgr` with CLAHE on its Lab lightness (tiles of about `tile_px`), or `bgr` itself when off.
cv::Mat equalizeContrast(const cv::Mat& bgr, const Normalization& norm);

}  // namespace crackscan::seg
