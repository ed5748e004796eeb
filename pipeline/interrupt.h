// Ctrl-C for long commands: SIGINT and SIGTERM set a flag instead of killing the process, and the
// work loops call throw_if_interrupted(), so the exception unwinds through the writers (which
// remove their .part files) and main() exits with 130 — nothing half-written is left behind.
// A second Ctrl-C while unwinding kills the process the default way.
//
//   install_interrupt_handler();               // once, in main()
//   for (...) { throw_if_interrupted(); ... }  // Error(kInterrupted)
#pragma once

namespace reenact::pipeline {

void install_interrupt_handler();
bool interrupted();
void throw_if_interrupted();

}  // namespace reenact::pipeline
