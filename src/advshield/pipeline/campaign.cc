#include "advshield/pipeline/campaign.h"

#include <filesystem>
#include <map>

#include "advshield/core/error.h"
#include "advshield/core/timing.h"
#include "advshield/io/files.h"
#include "advshield/io/yaml_map.h"

namespace advshield {

namespace fs = std::filesystem;

Campaign LoadCampaign(const std::string& path) {
  if (!fs::exists(path)) ThrowInput("campaign file '{}' does not exist", path);
  const fs::path dir = fs::absolute(fs::path(path)).parent_path();
  StrictMap m(ParseYaml(ReadFile(path), path), path);
  Campaign c;
  for (const std::string& config : m.Strings("configs", {})) c.configs.push_back((dir / config).string());
  if (c.configs.empty()) ThrowInput("{}: 'configs' must list at least one run config (YAML)", path);
  if (m.Has("out_root")) c.out_root = (dir / m.String("out_root", "")).string();
  m.Finish();
  return c;
}

std::vector<CampaignRun> RunCampaign(const Campaign& campaign, const PipelineOptions& options, int threads,
                                     bool keep_going, const std::function<void(size_t, const CampaignRun&)>& on_start,
                                     const std::function<void(size_t, const CampaignRun&)>& on_finish) {
  if (campaign.configs.empty()) ThrowInput("a campaign needs at least one run config");
  std::vector<RunConfig> configs;
  std::vector<CampaignRun> runs;
  std::map<std::string, std::string> names;  // name -> config
  for (const std::string& path : campaign.configs) {
    RunConfig cfg = LoadRunConfig(path);
    if (threads >= 0) cfg.threads = threads;
    const auto [it, fresh] = names.emplace(cfg.name, path);
    if (!fresh) {
      ThrowInput("configs '{}' and '{}' both have the name '{}' and would share a run directory; rename one",
                 it->second, path, cfg.name);
    }
    CampaignRun r;
    r.name = cfg.name;
    r.config = path;
    r.dir = (fs::path(campaign.out_root) / cfg.name).string();
    runs.push_back(r);
    configs.push_back(std::move(cfg));
  }
  EnsureWritableDirectory(campaign.out_root);
  for (size_t i = 0; i < configs.size(); ++i) {
    CampaignRun& r = runs[i];
    if (on_start) on_start(i, r);
    const Stopwatch clock;
    try {
      RunPipeline(configs[i], r.dir, options);
      r.ok = true;
    } catch (const InputError& e) {
      if (!keep_going) throw;
      r.error = e.what();
    }
    r.wall_seconds = clock.WallSeconds();
    if (on_finish) on_finish(i, r);
  }
  return runs;
}

}  // namespace advshield
