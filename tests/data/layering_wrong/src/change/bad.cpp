// change may use gpu, sensor, brep and core, but not the private headers of recon.
#include "facet/gpu/projection.hpp"
#include "recon/internal.hpp"
