#include "advshield/envs/system_file.h"

#include <filesystem>

#include "advshield/core/error.h"
#include "advshield/envs/classic/linear_system_file.h"
#include "advshield/envs/mujoco/mujoco_robot_file.h"
#include "advshield/io/files.h"
#include "advshield/io/yaml_map.h"

namespace advshield {

bool IsSystemFile(const std::string& name) { return name.ends_with(".yaml") || name.ends_with(".yml"); }

std::unique_ptr<Env> LoadSystemFile(const std::string& path) {
  const std::string text = ReadFile(path);
  const YAML::Node root = ParseYaml(text, path);
  const YAML::Node kind = root.IsMap() ? root["kind"] : YAML::Node();
  const std::string k = kind && kind.IsScalar() ? kind.as<std::string>() : "";
  if (k == "linear") return ParseLinearSystem(text, path);
  if (k == "mujoco") {
    return ParseMujocoRobot(text, path, std::filesystem::absolute(path).parent_path().string());
  }
  ThrowInput(
      "{}: 'kind' is '{}'; a system file starts with 'kind: linear' (docs/linear-systems.md) or 'kind: "
      "mujoco' (docs/mujoco-robots.md)",
      path, k);
}

}  // namespace advshield
