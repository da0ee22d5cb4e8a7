#pragma once
// Import of torchvision ImageNet checkpoints (`resnet50-*.pth`, `resnet101-*.pth`,
// `mobilenet_v3_large-*.pth`, as torchvision.models saves them) into our backbones. The file is read elsewhere (the
// zip + pickle reader of src/sam, `sam::readStateDict`); this maps its keys onto ours:
//   conv1 / bn1                      -> stem.0 / stem.1
//   layerL.B.{conv1,bn1,conv2,bn2,conv3,bn3} -> layerL.B.body.{0,1,3,4,6,7}
//   layerL.B.downsample.{0,1}        -> layerL.B.down.{0,1}
// The classifier (fc.*) is ignored. Dilation has no weights, so one checkpoint serves OS 32/16/8
// (torchvision's replace_stride_with_dilation places it as our backbone does). MobileNetV3 has
// torchvision's module names, so its keys map one to one.
#include <torch/torch.h>

#include <map>
#include <string>
#include <vector>

#include "seg/dataset.h"
#include "seg/model.h"

namespace crackscan::seg {

struct BackboneImportResult {
  int tensors_loaded = 0;            ///< parameters + buffers copied
  std::vector<std::string> ignored;  ///< checkpoint keys skipped on purpose (fc.*)
};

/// The torchvision key of one of our backbone keys ("layer1.0.body.3.weight" -> "layer1.0.conv2.weight").
/// Throws std::invalid_argument for a key that has no torchvision counterpart.
std::string torchvisionResNetKey(const std::string& our_key);

/// Copies a torchvision ResNet state dict into `net` (float32, keeping `net`'s memory format).
/// Every missing, unexpected and mis-shaped key is named in one std::runtime_error; `what` names
/// the source (the file). Nothing is copied unless everything matches.
BackboneImportResult importTorchvisionResNet(ResNetBackboneImpl& net,
                                             const std::map<std::string, torch::Tensor>& state_dict,
                                             const std::string& what);

/// torchvision's mobilenet_v3_large state dict (our keys are its `features.*`; `classifier.*` is
/// ignored). Errors as above.
BackboneImportResult importTorchvisionMobileNetV3(MobileNetV3BackboneImpl& net,
                                                  const std::map<std::string, torch::Tensor>& state_dict,
                                                  const std::string& what);

/// The import for `net`'s backbone (ResNet or MobileNetV3).
BackboneImportResult importTorchvisionBackbone(DeepLabV3PlusImpl& net,
                                               const std::map<std::string, torch::Tensor>& state_dict,
                                               const std::string& what);

/// The input normalisation torchvision's ImageNet weights expect (RGB mean / std on x / 255).
Normalization imageNetNormalization();

}  // namespace crackscan::seg
