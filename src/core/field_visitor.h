#pragma once
// The options convention: beside each XxxOptions struct, in the header that defines it,
//   template <class V> void visitFields(XxxOptions& o, V& v) { v("yaml_key", o.field, "[unit] meaning"); ... }
// lists the fields a config file sets, once. core/options_yaml.h reads, writes, key-checks and
// documents any such list; fields left out of it keep their defaults.
#include <string>
#include <utility>

namespace crackscan {

/// Forwards to `v` with `prefix` before every key, so a nested struct's own list can sit inside
/// a flat section (refinement: "qa_" + the keys of refine::QaOptions).
template <class V>
struct PrefixedKeys {
  V& v;
  std::string prefix;
  template <class T>
  void operator()(const std::string& key, T& field, const char* comment) {
    v(prefix + key, field, comment);
  }
};

template <class V>
PrefixedKeys<V> prefixKeys(V& v, std::string prefix) {
  return PrefixedKeys<V>{v, std::move(prefix)};
}

}  // namespace crackscan
