#pragma once
/// @file
/// Opening stores, and reading from them what the commands, the report and the GUI share: a
/// trial filter, a stored model, the name kept with a label change.

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/discriminator.h"
#include "storage/store.h"

namespace binpick::app {

/// Opens an existing store. @throws std::runtime_error with the store's reason.
std::unique_ptr<storage::Store> OpenStore(const std::string& path);
/// Opens the store at `path`, creating it when missing; with `replace`, an old store there (and
/// its WAL files) is removed first. @throws std::runtime_error with the store's reason.
std::unique_ptr<storage::Store> OpenOrCreateStore(const std::string& path, bool replace = false);
/// The name recorded with a label change: `by` when set, else $USER, else "unknown".
std::string WhoIs(const std::string& by);
/// A trial filter from the command line's --label, --outcome, --predicted, --source and
/// --model texts (empty: no filter). @throws std::invalid_argument naming a bad value.
storage::TrialFilter MakeFilter(const std::string& label, const std::string& outcome,
                                const std::string& predicted, const std::string& source,
                                int64_t model);
/// The store's model `id` as a discriminator. @throws std::runtime_error for an unknown id or
///   damaged bytes.
std::unique_ptr<core::Discriminator> LoadStoredModel(const storage::Store& store, int64_t id);

}  // namespace binpick::app
