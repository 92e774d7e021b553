#include "enclose/render/scene.hpp"

namespace enclose::render {

int Scene::target_index() const {
  for (std::size_t i = 0; i < cylinders.size(); ++i)
    if (cylinders[i].object_id == -1) return static_cast<int>(i);
  return -1;
}

}  // namespace enclose::render
