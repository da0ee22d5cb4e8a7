// replaced by the fusion sources
