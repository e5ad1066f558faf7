// The URDF rewriter: plan (walk the DOM, resolve, de-duplicate), process meshes in parallel,
// name files, edit the DOM in place, write. Nothing is written before every mesh is done, so an
// error leaves OUTPUT_DIR as it was.
#include "safehull/urdf.hpp"

#include <tinyxml2.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include "safehull/error.hpp"
#include "urdf_pipeline.hpp"
#include "urdf_xml.hpp"

namespace fs = std::filesystem;
using tinyxml2::XMLElement;

namespace safehull {

std::string sanitize_name(const std::string& name) {
  std::string out;
  for (char c : name) {
    const bool ok = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '-';
    out.push_back(ok ? c : '_');
    if (out.size() == 64) break;  // keeps paths short on every file system
  }
  // A leading '-' reads as an option to command-line tools.
  if (!out.empty() && out[0] == '-') out[0] = '_';
  return out.empty() ? "unnamed" : out;
}

namespace {

struct Source {
  std::string path;  ///< resolved file
  Vec3 scale = Vec3::Ones();
  Eigen::Isometry3d origin = Eigen::Isometry3d::Identity();  ///< applied to the mesh (visual mode)
};

// One conversion target: the <collision> elements it replaces and the meshes it must contain.
struct Unit {
  XMLElement* link = nullptr;
  std::string link_name;
  std::string where;  ///< for messages
  std::vector<XMLElement*> replaced;
  XMLElement* templ = nullptr;  ///< cloned for each new element (keeps origin etc.); null: fresh
  std::string base;             ///< new element names: <base>_hull_<k>
  std::vector<Source> sources;
  std::size_t job = 0;
};

struct Job {
  std::vector<Source> sources;
  std::string name;  ///< first source file, for messages
  urdf_pipeline::Result result;
  std::string error_file, error;   ///< non-empty error: failed
  std::vector<std::string> files;  ///< relative to OUTPUT_DIR, set when naming
};

std::uint64_t fnv1a(const std::string& bytes) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path, "cannot read");
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// Content, not path: identical files under different names (left/right legs) are one job.
std::string source_key(const Source& s, std::map<std::string, std::string>& hashes) {
  auto it = hashes.find(s.path);
  if (it == hashes.end()) {
    std::string bytes = read_bytes(s.path);
    char buffer[64];
    std::snprintf(buffer, sizeof buffer, "%016llx:%zu", (unsigned long long)fnv1a(bytes),
                  bytes.size());
    it = hashes.emplace(s.path, buffer).first;
  }
  std::string key = it->second;
  char number[32];
  for (int i = 0; i < 3; ++i) {
    std::snprintf(number, sizeof number, " %.17g", s.scale[i]);
    key += number;
  }
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) {
      std::snprintf(number, sizeof number, " %.17g", s.origin.matrix()(r, c));
      key += number;
    }
  return key + ";";
}

Mesh load_sources(const std::vector<Source>& sources) {
  Mesh all;
  for (const Source& s : sources) {
    Geometry g;
    g.kind = Geometry::Kind::mesh;
    g.filename = s.path;
    g.path = s.path;
    g.scale = s.scale;
    Mesh m = load_geometry_mesh(g);
    for (Vec3& v : m.vertices) v = s.origin * v;
    append_mesh(all, m);
  }
  return all;
}

void run_jobs(std::vector<Job>& jobs, const ConvertOptions& options) {
  unsigned threads = options.jobs ? options.jobs : std::thread::hardware_concurrency();
  threads = std::max(1u, std::min<unsigned>(threads, static_cast<unsigned>(jobs.size())));
  // Largest files first (longest processing time first): the big mesh of a robot does not start
  // last on an otherwise idle machine. Results stay in job order, so the output does not change.
  std::vector<std::size_t> order(jobs.size());
  std::vector<std::uintmax_t> bytes(jobs.size(), 0);
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    order[i] = i;
    for (const Source& s : jobs[i].sources) {
      std::error_code ec;
      const std::uintmax_t size = fs::file_size(s.path, ec);
      if (!ec) bytes[i] += size;
    }
  }
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return bytes[a] > bytes[b]; });
  std::atomic<std::size_t> next{0};
  std::size_t done = 0;
  std::mutex lock;
  auto work = [&]() {
    for (;;) {
      const std::size_t n = next++;
      if (n >= jobs.size()) return;
      Job& job = jobs[order[n]];
      try {
        const auto t0 = std::chrono::steady_clock::now();
        job.result = urdf_pipeline::process(load_sources(job.sources), options, job.name);
        job.result.seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      } catch (const Error& e) {
        job.error_file = e.file();
        job.error = e.problem();
      } catch (const std::exception& e) {
        job.error = e.what();
      } catch (...) {
        job.error = "unknown failure";
      }
      std::lock_guard<std::mutex> guard(lock);
      ++done;
      if (options.progress) options.progress(done, jobs.size());
    }
  };
  if (options.progress) options.progress(0, jobs.size());
  if (threads <= 1) {
    work();
    return;
  }
  std::vector<std::thread> pool;
  for (unsigned t = 0; t < threads; ++t) pool.emplace_back(work);
  for (std::thread& t : pool) t.join();
}

std::string canonical_path(const fs::path& p) {
  std::error_code ec;
  fs::path c = fs::weakly_canonical(fs::absolute(p), ec);
  return (ec ? fs::absolute(p).lexically_normal() : c).string();
}

bool is_plain_relative(const std::string& filename) {
  return filename.find("://") == std::string::npos && fs::path(filename).is_relative();
}

std::string lower(std::string s) {
  for (char& c : s)
    if (c >= 'A' && c <= 'Z') c = char(c - 'A' + 'a');
  return s;
}

// Names in the link that stay: the new ones must not repeat them.
std::set<std::string> kept_names(XMLElement* link, const std::set<XMLElement*>& replaced) {
  std::set<std::string> names;
  for (XMLElement* c = link->FirstChildElement("collision"); c;
       c = c->NextSiblingElement("collision"))
    if (!replaced.count(c) && c->Attribute("name")) names.insert(c->Attribute("name"));
  return names;
}

XMLElement* mesh_child(XMLElement* element) {
  XMLElement* geometry = element->FirstChildElement("geometry");
  XMLElement* shape = geometry ? geometry->FirstChildElement() : nullptr;
  return shape && std::string(shape->Name()) == "mesh" ? shape : nullptr;
}

}  // namespace

ConversionReport convert_urdf(const std::string& input_urdf, const std::string& output_dir,
                              const ConvertOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  ConversionReport report;
  if (output_dir.empty()) throw Error(output_dir, "empty output folder");
  if (options.max_hulls == 0) throw Error(input_urdf, "max-hulls must be at least 1");
  if (options.max_hull_vertices < 4) throw Error(input_urdf, "max-hull-vertices must be >= 4");
  if (!(options.epsilon > 0)) throw Error(input_urdf, "epsilon must be positive");

  tinyxml2::XMLDocument doc;
  urdf_xml::load_document(doc, input_urdf);
  XMLElement* robot = urdf_xml::robot_element(doc, input_urdf);
  const std::string robot_name = robot->Attribute("name") ? robot->Attribute("name") : "";
  const fs::path out_dir = fs::path(output_dir);
  const fs::path out_urdf = out_dir / (sanitize_name(robot_name) + ".urdf");
  report.output_urdf = out_urdf.string();
  std::set<std::string> input_files = {canonical_path(input_urdf)};
  if (input_files.count(canonical_path(out_urdf)))
    throw Error(report.output_urdf, "refusing to overwrite the input URDF");

  // Plan: walk the DOM (the parse validates every element as urdfdom would), resolve meshes.
  std::vector<Unit> units;
  std::vector<std::pair<XMLElement*, std::string>> relocated;  // kept relative mesh filenames
  for (XMLElement* link = robot->FirstChildElement("link"); link;
       link = link->NextSiblingElement("link")) {
    const char* lname = link->Attribute("name");
    if (!lname || !*lname) throw Error(input_urdf, "a <link> has no name");
    const std::string link_name = lname;
    struct Parsed {
      XMLElement* element;
      Geometry geometry;
      Eigen::Isometry3d origin;
      std::string where;
    };
    std::vector<Parsed> collisions, visuals;
    for (const char* kind : {"collision", "visual"}) {
      int index = 0;
      for (XMLElement* e = link->FirstChildElement(kind); e;
           e = e->NextSiblingElement(kind), ++index) {
        Parsed p{e, {}, Eigen::Isometry3d::Identity(), {}};
        p.where = "link '" + link_name + "' " + kind + " " + std::to_string(index) +
                  (e->Attribute("name") ? " '" + std::string(e->Attribute("name")) + "'" : "");
        if (XMLElement* origin = e->FirstChildElement("origin"))
          p.origin = urdf_xml::parse_origin(origin, input_urdf, p.where);
        XMLElement* geometry = e->FirstChildElement("geometry");
        if (!geometry) throw Error(input_urdf, p.where + ": no <geometry>");
        p.geometry = urdf_xml::parse_geometry(geometry, input_urdf, p.where);
        if (p.geometry.kind == Geometry::Kind::mesh) {
          try {
            p.geometry.path = resolve_mesh_path(p.geometry.filename, input_urdf, options.resolve);
            input_files.insert(canonical_path(p.geometry.path));
            if (is_plain_relative(p.geometry.filename))
              relocated.push_back({mesh_child(e), p.geometry.path});
          } catch (const Error& err) {
            // A mesh the conversion does not read (a visual, converting collisions) is only
            // carried over: stale visual paths are common and do not affect the result.
            bool read = std::string(kind) == "collision" || options.source == ConvertSource::visual;
            if (read && !options.skip_missing)
              throw Error(input_urdf, p.where + ": " + err.problem());
            report.warnings.push_back(p.where + ": " + err.problem() + "; kept as it is");
          }
        }
        (std::string(kind) == "collision" ? collisions : visuals).push_back(p);
      }
    }
    std::vector<const Parsed*> visual_meshes, mesh_collisions;
    for (const Parsed& v : visuals)
      if (v.geometry.kind == Geometry::Kind::mesh && !v.geometry.path.empty())
        visual_meshes.push_back(&v);
    for (const Parsed& c : collisions)
      if (c.geometry.kind == Geometry::Kind::mesh && !c.geometry.path.empty())
        mesh_collisions.push_back(&c);
    if (mesh_collisions.empty()) {
      // Only collision meshes are replaced; --source visual promises collisions containing the
      // visuals, which such a link (no collision, or primitives only) does not get: said aloud.
      if (options.source == ConvertSource::visual && !visual_meshes.empty())
        report.warnings.push_back("link '" + link_name +
                                  "' has visual meshes but no collision mesh to replace: not "
                                  "converted, its collision does not contain its visuals");
      continue;
    }
    if (options.source == ConvertSource::visual && !visual_meshes.empty()) {
      Unit u;
      u.link = link;
      u.link_name = link_name;
      u.where = "link '" + link_name + "' visual meshes";
      u.base = link_name;
      for (const Parsed* c : mesh_collisions) u.replaced.push_back(c->element);
      for (const Parsed* v : visual_meshes)
        u.sources.push_back({v->geometry.path, v->geometry.scale, v->origin});
      units.push_back(std::move(u));
      continue;
    }
    for (const Parsed* c : mesh_collisions) {
      Unit u;
      u.link = link;
      u.link_name = link_name;
      u.where = c->where + " mesh '" + c->geometry.filename + "'";
      u.base = c->element->Attribute("name") ? c->element->Attribute("name") : link_name;
      u.replaced.push_back(c->element);
      u.templ = c->element;
      u.sources.push_back({c->geometry.path, c->geometry.scale, Eigen::Isometry3d::Identity()});
      units.push_back(std::move(u));
    }
  }

  // De-duplicate by content and scale, in document order (so job order never depends on timing).
  std::vector<Job> jobs;
  {
    std::map<std::string, std::string> hashes;
    std::map<std::string, std::size_t> by_key;
    for (Unit& u : units) {
      std::string key;
      for (const Source& s : u.sources) key += source_key(s, hashes);
      auto [it, fresh] = by_key.emplace(key, jobs.size());
      if (fresh) {
        Job job;
        job.sources = u.sources;
        job.name = u.sources.front().path;
        jobs.push_back(std::move(job));
      }
      u.job = it->second;
    }
  }
  report.unique_meshes = jobs.size();
  run_jobs(jobs, options);

  // Failures surface in document order: the first failing unit decides the message.
  std::vector<bool> unit_ok(units.size(), true);
  for (std::size_t i = 0; i < units.size(); ++i) {
    const Job& job = jobs[units[i].job];
    if (!job.result.warning.empty())
      report.warnings.push_back(units[i].where + ": " + job.result.warning);
    if (job.error.empty()) continue;
    const std::string message = units[i].where + ": " + job.error;
    if (!options.skip_missing)
      throw Error(job.error_file.empty() ? input_urdf : job.error_file, message);
    report.warnings.push_back(message + "; kept as it is");
    unit_ok[i] = false;
  }

  // Name the files, first user first; names compared case-insensitively for every file system.
  const fs::path mesh_dir = out_dir / "meshes";
  std::set<std::string> taken;
  std::vector<bool> named(jobs.size(), false);
  for (std::size_t i = 0; i < units.size(); ++i) {
    if (!unit_ok[i] || named[units[i].job]) continue;
    Job& job = jobs[units[i].job];
    named[units[i].job] = true;
    const std::string stem = sanitize_name(units[i].link_name);
    for (int attempt = 1;; ++attempt) {
      const std::string s = attempt == 1 ? stem : stem + "-" + std::to_string(attempt);
      std::vector<std::string> files;
      bool free = true;
      for (std::size_t k = 0; k < job.result.outputs.size() && free; ++k) {
        files.push_back("meshes/" + s + "_" + std::to_string(k) + ".obj");
        free = !taken.count(lower(files.back())) &&
               !input_files.count(canonical_path(out_dir / files.back()));
      }
      if (!free) continue;
      for (const std::string& f : files) taken.insert(lower(f));
      job.files = files;
      break;
    }
  }

  // Edit the DOM. Kept relative filenames first: they must still name the same files.
  std::set<XMLElement*> replaced_meshes;
  for (std::size_t i = 0; i < units.size(); ++i)
    if (unit_ok[i])
      for (XMLElement* e : units[i].replaced) replaced_meshes.insert(mesh_child(e));
  for (auto& [mesh, path] : relocated) {
    if (!mesh || replaced_meshes.count(mesh)) continue;
    fs::path rel = fs::absolute(path).lexically_normal().lexically_relative(
        fs::absolute(out_dir).lexically_normal());
    if (!rel.empty()) mesh->SetAttribute("filename", rel.generic_string().c_str());
  }
  std::map<std::string, std::size_t> link_index;
  std::vector<bool> job_reported(jobs.size(), false);
  for (std::size_t i = 0; i < units.size(); ++i) {
    if (!unit_ok[i]) continue;
    Unit& u = units[i];
    const Job& job = jobs[u.job];
    std::set<std::string> names =
        kept_names(u.link, std::set<XMLElement*>(u.replaced.begin(), u.replaced.end()));
    XMLElement* anchor = u.replaced.front();
    for (std::size_t k = 0; k < job.files.size(); ++k) {
      const std::string suffix = options.mode == ConvertMode::hulls ? "_hull_" + std::to_string(k)
                                                                    : std::string("_bounding_mesh");
      std::string name = u.base + suffix;
      for (int n = 2; names.count(name); ++n) name = u.base + suffix + "_" + std::to_string(n);
      names.insert(name);
      const std::string filename = options.package.empty()
                                       ? job.files[k]
                                       : "package://" + options.package + "/" + job.files[k];
      XMLElement* element = nullptr;
      if (u.templ) {
        element = u.templ->DeepClone(&doc)->ToElement();
        XMLElement* mesh = mesh_child(element);
        mesh->SetAttribute("filename", filename.c_str());
        mesh->DeleteAttribute("scale");
      } else {
        element = doc.NewElement("collision");
        XMLElement* origin = element->InsertNewChildElement("origin");
        origin->SetAttribute("xyz", "0 0 0");
        origin->SetAttribute("rpy", "0 0 0");
        element->InsertNewChildElement("geometry")
            ->InsertNewChildElement("mesh")
            ->SetAttribute("filename", filename.c_str());
      }
      element->SetAttribute("name", name.c_str());
      u.link->InsertAfterChild(anchor, element);
      anchor = element;
    }
    for (XMLElement* e : u.replaced) u.link->DeleteChild(e);

    auto [it, fresh] = link_index.emplace(u.link_name, report.links.size());
    if (fresh) {
      report.links.emplace_back();
      report.links.back().link = u.link_name;
      report.links.back().shared = true;
    }
    LinkReport& lr = report.links[it->second];
    lr.input_meshes += u.sources.size();
    lr.input_triangles += job.result.input_triangles;
    lr.input_vertices += job.result.input_vertices;
    lr.hulls += job.files.size();
    for (const Mesh& m : job.result.outputs) lr.vertices += m.vertices.size();
    lr.distance_bound = std::max(lr.distance_bound, job.result.distance_bound);
    lr.diagonal = std::max(lr.diagonal, job.result.diagonal);
    if (!job_reported[u.job]) {
      lr.seconds += job.result.seconds;
      lr.shared = false;
      job_reported[u.job] = true;
    }
    lr.files.insert(lr.files.end(), job.files.begin(), job.files.end());
  }

  // Write: meshes first, the URDF last, each atomically.
  std::error_code ec;
  fs::create_directories(mesh_dir, ec);
  if (ec) throw Error(mesh_dir.string(), "cannot create the output folder: " + ec.message());
  for (const Job& job : jobs)
    for (std::size_t k = 0; k < job.files.size(); ++k)
      save_mesh((out_dir / job.files[k]).string(), job.result.outputs[k]);
  tinyxml2::XMLPrinter printer;
  doc.Print(&printer);
  write_file_atomic(out_urdf.string(), printer.CStr());
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

}  // namespace safehull
