# seg: DeepLabv3+ crack segmentation (LibTorch, CPU).
# Global so the torch targets propagate to targets that link crackscan_seg elsewhere.
set(CMAKE_FIND_PACKAGE_TARGETS_GLOBAL ON)
find_package(Torch REQUIRED)
set(CMAKE_FIND_PACKAGE_TARGETS_GLOBAL OFF)
crackscan_add_library(crackscan_seg
  SOURCES model.cc mobilenet_v3.cc backbone_import.cc dataset.cc metrics.cc model_io.cc infer.cc train.cc shape_filter.cc prob_cache.cc
  DEPS crackscan_core ${TORCH_LIBRARIES} opencv_core opencv_imgproc opencv_imgcodecs opencv_ximgproc
       nlohmann_json::nlohmann_json)
crackscan_add_test(seg_test
  SOURCES seg_test.cc
  DEPS crackscan_seg)
# Evaluation of refined masks: above both seg and refine (neither depends on the other).
crackscan_add_library(crackscan_seg_eval SOURCES refine_eval.cc DEPS crackscan_seg crackscan_refine)
crackscan_add_test(seg_eval_test SOURCES mask_eval_test.cc DEPS crackscan_seg_eval)
crackscan_add_test(shape_filter_test
  SOURCES shape_filter_test.cc
  DEPS crackscan_seg)
# Parity of the torchvision import (runs /usr/bin/python3 with python3-torchvision; skips without).
# Reads the checkpoints with src/sam's torch.save reader, as `segment train --init` does.
crackscan_add_test(seg_import_test
  SOURCES backbone_import_test.cc
  DEPS crackscan_seg crackscan_sam)
