#include "io/point_cloud.h"
