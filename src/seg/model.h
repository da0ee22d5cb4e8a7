#pragma once
// DeepLabv3+ (Chen et al. 2018) with a ResNet backbone: atrous ResNet encoder, ASPP, and a decoder
// that fuses stride-4 low-level features. One output logit per pixel (crack vs background).
#include <torch/torch.h>

#include <string>
#include <vector>

namespace crackscan::seg {

/// Architecture options; stored beside the weights (model JSON) so a file rebuilds its network.
struct SegModelConfig {
  std::string backbone = "resnet18";  ///< resnet18 | resnet34 | resnet50 | resnet101 | mobilenet_v3_large
  int width = 32;                     ///< ResNet stem channels; 64 is the paper's ResNet, 32 the light CPU one (MobileNet: unused)
  int output_stride = 16;             ///< 16 or 8 (layer4 / layer3+4 dilated instead of strided); MobileNet: 16
  int aspp_channels = 128;            ///< ASPP branch width (256 in the paper)
  std::vector<int> aspp_rates = {6, 12, 18};  ///< atrous rates at OS 16; doubled at OS 8
  bool aspp_pooling = true;           ///< image-level pooling branch
  int low_level_channels = 24;        ///< low-level projection (48 in the paper)
  int decoder_channels = 64;          ///< decoder 3x3 conv width (256 in the paper)
  double dropout = 0.1;               ///< after the ASPP projection

  /// Throws std::invalid_argument naming the bad field.
  void check() const;
  /// The ResNet-101 configuration of the paper (widths 64/256/48/256).
  static SegModelConfig paperResNet101();
};

/// One residual stage output set: low-level (stride 4) and high-level (stride OS) features.
struct BackboneFeatures {
  torch::Tensor low;   ///< [N, C_low, H/4, W/4]
  torch::Tensor high;  ///< [N, C_high, H/OS, W/OS]
};

class ResNetBackboneImpl : public torch::nn::Module {
 public:
  explicit ResNetBackboneImpl(const SegModelConfig& cfg);
  BackboneFeatures forward(const torch::Tensor& x);
  int lowChannels() const { return low_channels_; }
  int highChannels() const { return high_channels_; }

 private:
  torch::nn::Sequential stem_{nullptr}, layer1_{nullptr}, layer2_{nullptr}, layer3_{nullptr},
      layer4_{nullptr};
  int low_channels_ = 0, high_channels_ = 0;
};
TORCH_MODULE(ResNetBackbone);

/// MobileNetV3-Large (Howard et al. 2019) laid out as torchvision's `features` (same module names,
/// so its checkpoints load key for key), with the last stage dilated (rate 2, as torchvision's
/// `dilated=True`): output stride 16. Low-level features after features.3 (stride 4, 24 channels),
/// high-level after features.16 (960 channels).
class MobileNetV3BackboneImpl : public torch::nn::Module {
 public:
  MobileNetV3BackboneImpl();
  BackboneFeatures forward(const torch::Tensor& x);
  int lowChannels() const { return 24; }
  int highChannels() const { return 960; }

 private:
  torch::nn::Sequential features_{nullptr};
};
TORCH_MODULE(MobileNetV3Backbone);

class AsppImpl : public torch::nn::Module {
 public:
  AsppImpl(int in_channels, int out_channels, const std::vector<int>& rates, bool pooling,
           double dropout);
  torch::Tensor forward(const torch::Tensor& x);

 private:
  std::vector<torch::nn::Sequential> branches_;
  torch::nn::Sequential pool_{nullptr}, project_{nullptr};
};
TORCH_MODULE(Aspp);

class DeepLabV3PlusImpl : public torch::nn::Module {
 public:
  explicit DeepLabV3PlusImpl(const SegModelConfig& cfg);
  /// x: [N, 3, H, W] normalised; returns logits [N, 1, H, W]. Any H, W >= 32.
  torch::Tensor forward(const torch::Tensor& x);
  const SegModelConfig& config() const { return cfg_; }
  /// The backbone for a torchvision weight import: one of the two is set (the other is null).
  ResNetBackbone& backbone() { return backbone_; }
  MobileNetV3Backbone& mobilenet() { return mobilenet_; }

 private:
  SegModelConfig cfg_;
  ResNetBackbone backbone_{nullptr};
  MobileNetV3Backbone mobilenet_{nullptr};
  Aspp aspp_{nullptr};
  torch::nn::Sequential low_proj_{nullptr}, decoder_{nullptr};
  torch::nn::Conv2d classifier_{nullptr};
};
TORCH_MODULE(DeepLabV3Plus);

/// "cpu", "cuda" or "cuda:N" (the --device of segment train / predict / eval). Throws
/// std::invalid_argument for another name, std::runtime_error naming docs/pretrained.md when CUDA
/// is asked for and this LibTorch has none or sees no GPU (Debian's LibTorch is CPU-only).
torch::Device parseDevice(const std::string& name);

/// Number of parameters (for logs and size checks).
int64_t parameterCount(torch::nn::Module& m);

}  // namespace crackscan::seg
