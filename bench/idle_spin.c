#define _GNU_SOURCE
#include <pthread.h>
#include <sched.h>
#include <stdio.h>
#include <unistd.h>
static void* spin(void* arg){ long c=(long)arg; cpu_set_t s; CPU_ZERO(&s); CPU_SET(c,&s); pthread_setaffinity_np(pthread_self(),sizeof s,&s);
 struct sched_param p={0}; if(pthread_setschedparam(pthread_self(),SCHED_IDLE,&p)) perror("idle");
 for(;;) __builtin_ia32_pause(); return 0;}
int main(){ long n=sysconf(_SC_NPROCESSORS_ONLN); pthread_t t[64]; for(long i=0;i<n;i++) pthread_create(&t[i],0,spin,(void*)i); pause(); }
