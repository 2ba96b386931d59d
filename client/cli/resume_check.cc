#include "client/cli/resume_check.h"

#include <google/protobuf/text_format.h>
#include <google/protobuf/util/field_comparator.h>
#include <google/protobuf/util/message_differencer.h>

#include <vector>

namespace perch::cli {
namespace {

using google::protobuf::FieldDescriptor;
using google::protobuf::Message;
using google::protobuf::util::MessageDifferencer;

// The text of one field's value in `msg` (a repeated field's element when index >= 0).
std::string ValueText(const Message& msg, const FieldDescriptor* field, int index) {
  std::string out;
  google::protobuf::TextFormat::Printer printer;
  printer.SetSingleLineMode(true);
  printer.PrintFieldValueToString(msg, field, index, &out);
  if (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}

// Records "path: old in the interrupted run, new now" for each leaf that differs.
class Recorder : public MessageDifferencer::Reporter {
 public:
  explicit Recorder(std::vector<std::string>* lines) : lines_(lines) {}

  void ReportAdded(const Message&, const Message& m2,
                   const std::vector<MessageDifferencer::SpecificField>& path) override {
    lines_->push_back(Path(path) + ": not set in the interrupted run, " + Value(m2, path, true) +
                      " now");
  }
  void ReportDeleted(const Message& m1, const Message&,
                     const std::vector<MessageDifferencer::SpecificField>& path) override {
    lines_->push_back(Path(path) + ": " + Value(m1, path, false) +
                      " in the interrupted run, not set now");
  }
  void ReportModified(const Message& m1, const Message& m2,
                      const std::vector<MessageDifferencer::SpecificField>& path) override {
    if (!path.empty() && path.back().field &&
        path.back().field->cpp_type() == FieldDescriptor::CPPTYPE_MESSAGE) {
      return;  // its differing leaves are reported one by one
    }
    lines_->push_back(Path(path) + ": " + Value(m1, path, false) + " in the interrupted run, " +
                      Value(m2, path, true) + " now");
  }

 private:
  static std::string Path(const std::vector<MessageDifferencer::SpecificField>& path) {
    std::string out;
    for (const auto& f : path) {
      if (!f.field) continue;
      out += (out.empty() ? "" : ".") + f.field->name();
      if (f.field->is_repeated() && f.index >= 0) out += "[" + std::to_string(f.index) + "]";
    }
    return out;
  }
  // The leaf's value: the reporter hands the top-level messages; walk down to the leaf's
  // parent (using the indices of the side asked for).
  static std::string Value(const Message& top,
                           const std::vector<MessageDifferencer::SpecificField>& path,
                           bool second) {
    auto index_of = [second](const MessageDifferencer::SpecificField& f) {
      return second && f.new_index >= 0 ? f.new_index : f.index;
    };
    const Message* m = &top;
    for (size_t i = 0; i + 1 < path.size(); ++i) {
      const auto& f = path[i];
      if (!f.field || f.field->cpp_type() != FieldDescriptor::CPPTYPE_MESSAGE) return "?";
      m = f.field->is_repeated() ? &m->GetReflection()->GetRepeatedMessage(*m, f.field, index_of(f))
                                 : &m->GetReflection()->GetMessage(*m, f.field);
    }
    const auto& leaf = path.back();
    if (!leaf.field) return "?";
    if (leaf.field->is_repeated()) {
      const int n = m->GetReflection()->FieldSize(*m, leaf.field);
      const int index = index_of(leaf);
      if (index < 0 || index >= n) return "?";
      return ValueText(*m, leaf.field, index);
    }
    return ValueText(*m, leaf.field, -1);
  }
  std::vector<std::string>* lines_;
};

}  // namespace

std::string DescribeSweepDifferences(const perch::v1::SweepSpec& interrupted,
                                     const perch::v1::SweepSpec& given, int max_fields) {
  std::vector<std::string> lines;
  Recorder recorder(&lines);
  MessageDifferencer differencer;
  differencer.ReportDifferencesTo(&recorder);
  if (differencer.Compare(interrupted, given)) return "";
  std::string out;
  for (size_t i = 0; i < lines.size(); ++i) {
    if (static_cast<int>(i) == max_fields) {
      out += "\n  ... (" + std::to_string(lines.size() - i) + " more)";
      break;
    }
    out += "\n  " + lines[i];
  }
  if (out.empty()) out = "\n  (the resolved sweeps differ)";
  return out;
}

}  // namespace perch::cli
