// replaced by the segmentation sources
