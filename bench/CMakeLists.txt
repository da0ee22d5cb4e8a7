# benchmarks are added by each stage
