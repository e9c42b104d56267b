#pragma once
/// Internal: Mitsuba 3 XML → plain records (the "parse" half of parse-then-build).
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "delight/core/error.h"

namespace delight::scene::xml {

/// One XML element after `$name` substitution, `<include>` merging and `<default>`/`<path>`
/// removal. For `<ref>`, `id` holds the referenced id.
struct Record {
    std::string tag;   ///< element name ("shape", "float", "ref", …)
    std::string type;  ///< `type` attribute ("" when absent)
    std::string name;  ///< `name` attribute ("" when absent)
    std::string id;    ///< `id` attribute (for `<ref>`: the referenced id)
    std::vector<std::pair<std::string, std::string>> attributes;  ///< all attributes, substituted
    std::vector<Record> children;
    Location loc;      ///< where the element starts (its '<')

    /// The attribute's value, or nullptr when absent.
    const std::string* attr(const std::string& key) const;
};

/// A parsed scene file.
struct Document {
    Record root;                              ///< the `<scene>` element
    std::string scene_dir;                    ///< directory of the top-level file
    std::vector<std::string> search_paths;    ///< `<path value>` folders, resolved
    std::map<std::string, const Record*> ids; ///< every element that declared an `id`
    std::vector<std::string> files;           ///< every XML file read: the top-level one, then its includes
};

/// Parses `path` (and its includes). `defines` override `<default>` values. Throws Error(Input).
/// Checks: well-formed XML, known tags and attributes, defined `$names`, unique ids, no dangling refs.
Document parse_file(const std::string& path, const std::map<std::string, std::string>& defines);

/// Finds `filename` relative to the scene directory, then each `<path>`; throws Error(Input) at
/// `loc` naming the file when it is in none of them.
std::string resolve_file(const Document& doc, const std::string& filename, const Location& loc);

}  // namespace delight::scene::xml
