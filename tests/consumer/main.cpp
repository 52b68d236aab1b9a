// A controller's code: links the installed facet and builds a box.
#include <facet/brep/brep.hpp>
#include <facet/brep/shapes.hpp>
#include <facet/version.hpp>

#include <iostream>

int main() {
  const auto box = facet::brep::BRep::build(facet::brep::shapes::box({0.1, 0.2, 0.3}));
  std::cout << "consumer: facet " << facet::kVersion << ", box has " << box.faces().size() << " faces, "
            << (box.validate().empty() ? "valid" : "INVALID") << "\n";
  return box.validate().empty() ? 0 : 1;
}
