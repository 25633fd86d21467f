#include "app/workflows/stores.h"

#include <cstdlib>
#include <filesystem>
#include <stdexcept>

namespace binpick::app {

using storage::Store;

std::unique_ptr<Store> OpenStore(const std::string& path) {
  auto store = Store::Open(path, Store::Mode::kOpenExisting);
  if (!store) throw std::runtime_error(store.error());
  return std::move(store).value();
}

std::unique_ptr<Store> OpenOrCreateStore(const std::string& path, bool replace) {
  if (replace && storage::IsStoreUrl(path)) {
    throw std::invalid_argument(
        "--replace removes store files; a store on PostgreSQL is emptied with dropdb and createdb");
  }
  if (replace) {
    for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(path + suffix);
  }
  auto store = Store::Open(path, Store::Mode::kCreate);
  if (!store) throw std::runtime_error(store.error());
  return std::move(store).value();
}

std::string WhoIs(const std::string& by) {
  if (!by.empty()) return by;
  if (const char* user = std::getenv("USER"); user != nullptr && *user != '\0') return user;
  return "unknown";
}

std::unique_ptr<core::Discriminator> LoadStoredModel(const Store& store, int64_t id) {
  const auto record = store.LoadModel(id);
  if (!record)
    throw std::runtime_error("no model with id " + std::to_string(id) + " in " +
                             store.path().string());
  try {
    return core::DeserializeModel(record->bytes);
  } catch (const core::ModelFormatError& e) {
    throw std::runtime_error("model " + std::to_string(id) + ": " + e.what());
  }
}

storage::TrialFilter MakeFilter(const std::string& label, const std::string& outcome,
                                const std::string& predicted, const std::string& source,
                                int64_t model) {
  storage::TrialFilter f;
  if (!label.empty()) {
    f.label = storage::ParseLabel(label);
    if (!f.label)
      throw std::invalid_argument("--label must be " + storage::kLabelNames.Alternatives() +
                                  ", got " + label);
  }
  if (!outcome.empty()) {
    f.outcome = storage::ParseOutcome(outcome);
    if (!f.outcome)
      throw std::invalid_argument("--outcome must be " + storage::kOutcomeNames.Alternatives() +
                                  ", got " + outcome);
  }
  if (!predicted.empty()) {
    if (predicted != "success" && predicted != "failure") {
      throw std::invalid_argument("--predicted must be success or failure, got " + predicted);
    }
    f.predicted_success = predicted == "success";
  }
  if (!source.empty()) {
    f.source = storage::ParseSource(source);
    if (!f.source)
      throw std::invalid_argument("--source must be " + storage::kSourceNames.Alternatives() +
                                  ", got " + source);
  }
  if (model > 0) f.model_id = model;
  return f;
}

}  // namespace binpick::app
