#include "cli/exit_status.h"

#include "common/errors.h"
#include "common/external_tool_error.h"
#include "common/file_io.h"

namespace hoverlab::cli {

int ReportFailure(const std::exception_ptr& error, std::ostream& err) {
  try {
    std::rethrow_exception(error);
  } catch (const InputError& e) {
    err << "hoverlab: error: " << e.what() << "\n";
    return 2;
  } catch (const NumericalError& e) {
    err << "hoverlab: error: " << e.what() << "\n";
    return 2;
  } catch (const ExternalToolError& e) {
    err << "hoverlab: error: " << e.what() << "\n";
    return 1;
  } catch (const InternalError& e) {
    err << "hoverlab: internal error: " << e.what() << "\n"
        << "hoverlab: this is a bug in hoverlab, not in your input: please report it with this message, "
           "the command line, the input files and the version (hoverlab "
        << Version() << ")\n";
    return 1;
  } catch (const std::exception& e) {
    err << "hoverlab: internal error: " << e.what() << "\n";
    return 1;
  } catch (...) {
    err << "hoverlab: internal error: an exception that is not a std::exception\n";
    return 1;
  }
}

}  // namespace hoverlab::cli
