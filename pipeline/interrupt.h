// Ctrl-C for long commands: SIGINT and SIGTERM set a flag instead of killing the process, and the
// work loops call throw_if_interrupted(), so the exception unwinds through the writers (which
// remove their .part files) and main() exits with 130 — nothing half-written is left behind.
// A second Ctrl-C while unwinding kills the process the default way. Installed only by the
// commands whose loops poll (transfer, sample): any other command keeps the default (it dies at
// once; its writers' .part files are never renamed into place).
//
//   install_interrupt_handler();               // at the start of a polling command
//   for (...) { throw_if_interrupted(); ... }  // Error(kInterrupted)
#pragma once

namespace reenact::pipeline {

void install_interrupt_handler();
bool interrupted();
void throw_if_interrupted();

}  // namespace reenact::pipeline
